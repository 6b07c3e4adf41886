#include "atu/render/interpolate.h"

#include <gtest/gtest.h>

#include "atu/geometry/primitives.h"
#include "atu/render/project.h"

namespace atu::render {
namespace {

// Reference: the same face choice, barycentrics from a ray-plane intersection in the camera
// frame written with libtorch ops (an independent formula), autograd for gradients.
torch::Tensor reference_image(const torch::Tensor& vertices, const torch::Tensor& faces, const Camera& cam,
                              const torch::Tensor& face_id, const torch::Tensor& attributes) {
  const auto o = vertices.options();
  const int h = cam.height, w = cam.width;
  torch::Tensor r = torch::empty({3, 3}, torch::kFloat64), t = torch::empty({3}, torch::kFloat64);
  for (int i = 0; i < 3; ++i) {
    t[i] = cam.cam_from_world_translation[i];
    for (int j = 0; j < 3; ++j) r[i][j] = cam.cam_from_world_rotation(i, j);
  }
  const torch::Tensor in_cam = torch::matmul(vertices, r.to(o).t()) + t.to(o);  // (V,3)
  const torch::Tensor ids = face_id.reshape(-1);
  const torch::Tensor covered = (ids >= 0).nonzero().squeeze(1);
  const torch::Tensor fidx = ids.index_select(0, covered);
  const torch::Tensor ys = torch::div(covered, w, "floor").to(o) + 0.5, xs = torch::remainder(covered, w).to(o) + 0.5;
  const torch::Tensor ray = torch::stack({(xs - cam.cx) / cam.fx, (ys - cam.cy) / cam.fy, torch::ones_like(xs)}, 1);
  const torch::Tensor tri = faces.index_select(0, fidx);  // (N,3)
  const torch::Tensor a = in_cam.index_select(0, tri.select(1, 0)), b = in_cam.index_select(0, tri.select(1, 1)),
                      c = in_cam.index_select(0, tri.select(1, 2));
  const torch::Tensor e1 = b - a, e2 = c - a;
  const torch::Tensor pvec = torch::cross(ray, e2, 1);
  const torch::Tensor det = (e1 * pvec).sum(1);
  const torch::Tensor tvec = -a;
  const torch::Tensor u = (tvec * pvec).sum(1) / det;
  const torch::Tensor qvec = torch::cross(tvec, e1, 1);
  const torch::Tensor vv = (ray * qvec).sum(1) / det;
  const torch::Tensor bary = torch::stack({1 - u - vv, u, vv}, 1);  // (N,3)
  const torch::Tensor attr = attributes[0];
  const torch::Tensor values = bary.select(1, 0).unsqueeze(1) * attr.index_select(0, tri.select(1, 0)) +
                               bary.select(1, 1).unsqueeze(1) * attr.index_select(0, tri.select(1, 1)) +
                               bary.select(1, 2).unsqueeze(1) * attr.index_select(0, tri.select(1, 2));
  torch::Tensor image = torch::zeros({h * w, attributes.size(2)}, o);
  image = image.index_put({covered}, values);
  return image.reshape({1, h, w, -1});
}

struct Scene {
  torch::Tensor vertices, faces, attributes;
  Camera cam;
};

Scene scene(int w, int h, int channels) {
  const geometry::TriangleMesh s = geometry::make_uv_sphere({0.05f, -0.03f, 0}, 0.6f, 8, 12);
  Scene out;
  out.vertices = torch::from_blob(const_cast<float*>(s.vertices.data()), {1, s.num_vertices(), 3}).to(torch::kFloat64);
  out.faces = torch::from_blob(const_cast<int*>(s.faces.data()), {s.num_faces(), 3}, torch::kInt32).to(torch::kInt64);
  torch::manual_seed(5);
  out.attributes = torch::randn({1, s.num_vertices(), channels}, torch::kFloat64);
  out.cam = orbit_camera(25, 15, 2.2f, 45, w, h);
  return out;
}

TEST(Interpolate, KernelMatchesRayCastingReference) {
  for (auto [w, h] : {std::pair{33, 27}, std::pair{20, 36}}) {
    Scene s = scene(w, h, 5);
    torch::Tensor v1 = s.vertices.clone().requires_grad_(true), v2 = s.vertices.clone().requires_grad_(true);
    torch::Tensor a1 = s.attributes.clone().requires_grad_(true), a2 = s.attributes.clone().requires_grad_(true);
    const Interpolated out = interpolate(v1, s.faces, {s.cam}, h, w, a1);
    ASSERT_GT(out.mask.sum().item<int64_t>(), 100);
    const torch::Tensor ref = reference_image(v2[0], s.faces, s.cam, out.face_id[0], a2);
    EXPECT_LT((out.image - ref).abs().max().item<double>(), 1e-5);
    const torch::Tensor weights = torch::randn_like(ref);
    (out.image * weights).sum().backward();
    (ref * weights).sum().backward();
    EXPECT_LT((a1.grad() - a2.grad()).abs().max().item<double>(), 1e-5);
    EXPECT_LT((v1.grad() - v2.grad()).abs().max().item<double>(), 1e-5 * std::max(1.0, v2.grad().abs().max().item<double>()));
  }
}

TEST(Interpolate, GradientsMatchFiniteDifferences) {
  Scene s = scene(24, 22, 3);
  const torch::Tensor weights = torch::randn({1, 22, 24, 3}, torch::kFloat64);
  auto loss = [&](const torch::Tensor& v, const torch::Tensor& a) { return (interpolate(v, s.faces, {s.cam}, 22, 24, a).image * weights).sum(); };
  torch::Tensor v = s.vertices.clone().requires_grad_(true), a = s.attributes.clone().requires_grad_(true);
  const auto g = torch::autograd::grad({loss(v, a)}, {v, a});
  const double step = 1e-7;
  for (int which = 0; which < 2; ++which) {
    const torch::Tensor base = which == 0 ? s.vertices : s.attributes;
    torch::Tensor fd = torch::zeros_like(base);
    for (int64_t i = 0; i < base.numel(); ++i) {
      torch::Tensor plus = base.clone(), minus = base.clone();
      plus.view({-1})[i] += step;
      minus.view({-1})[i] -= step;
      const double lp = which == 0 ? loss(plus, s.attributes).item<double>() : loss(s.vertices, plus).item<double>();
      const double lm = which == 0 ? loss(minus, s.attributes).item<double>() : loss(s.vertices, minus).item<double>();
      fd.view({-1})[i] = (lp - lm) / (2 * step);
    }
    const double relative = ((g[which] - fd).norm() / fd.norm()).item<double>();
    std::printf("interpolate %s: relative error vs finite differences %.2e\n", which == 0 ? "vertices" : "attributes", relative);
    EXPECT_LT(relative, 1e-3) << (which == 0 ? "vertices" : "attributes");
  }
}

TEST(Interpolate, SharedAttributesBatchesAndEdgeCases) {
  Scene s = scene(30, 25, 64);
  // B = 8 with shared (1,V,C) attributes equals B separate renders.
  torch::Tensor v8 = s.vertices.expand({8, -1, -1}).clone();
  for (int b = 0; b < 8; ++b) v8[b] += 0.02 * b;
  std::vector<Camera> cams(8, s.cam);
  const Interpolated all = interpolate(v8, s.faces, cams, 25, 30, s.attributes);
  for (int b : {0, 7}) {
    const Interpolated one = interpolate(v8.narrow(0, b, 1), s.faces, {s.cam}, 25, 30, s.attributes);
    EXPECT_TRUE(torch::allclose(all.image[b], one.image[0]));
  }
  // Off-screen: empty mask, zero image, finite gradients.
  torch::Tensor far = (s.vertices + 100).requires_grad_(true);
  torch::Tensor attr = s.attributes.clone().requires_grad_(true);
  const Interpolated empty = interpolate(far, s.faces, {s.cam}, 25, 30, attr);
  EXPECT_EQ(empty.mask.sum().item<int64_t>(), 0);
  empty.image.sum().backward();
  EXPECT_EQ(attr.grad().abs().max().item<double>(), 0.0);
  // A face crossing the near plane: drawn clipped, no NaN anywhere.
  torch::Tensor quad = torch::tensor({{{-2.0, 0.5, -3.0}, {2.0, 0.5, -3.0}, {2.0, 0.5, 10.0}, {-2.0, 0.5, 10.0}}}, torch::kFloat64)
                           .requires_grad_(true);
  const torch::Tensor qf = torch::tensor({{0, 1, 2}, {0, 2, 3}}, torch::kInt64);
  const Camera floor_cam = look_at({0, 0, 0}, {0, 0, 1}, {0, -1, 0}, 90, 21, 19);
  torch::Tensor qa = torch::rand({1, 4, 2}, torch::kFloat64).requires_grad_(true);
  const Interpolated clipped = interpolate(quad, qf, {floor_cam}, 19, 21, qa);
  EXPECT_GT(clipped.mask.sum().item<int64_t>(), 20);
  clipped.image.sum().backward();
  EXPECT_TRUE(torch::isfinite(clipped.image).all().item<bool>());
  EXPECT_TRUE(torch::isfinite(quad.grad()).all().item<bool>());
  EXPECT_TRUE(torch::isfinite(qa.grad()).all().item<bool>());
}

}  // namespace
}  // namespace atu::render
