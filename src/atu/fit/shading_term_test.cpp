#include "atu/fit/shading_term.h"

#include <gtest/gtest.h>

#include "atu/body/rotation.h"
#include "atu/fit/finite_differences_testing.h"
#include "atu/geometry/primitives.h"
#include "atu/render/shade.h"

namespace atu::fit {
namespace {

using testing::expect_gradient_matches_finite_differences;

torch::Tensor tensor_of(const MatX3f& m) {  // (1,V,3) float32
  return torch::from_blob(const_cast<float*>(m.data()), {m.rows(), 3}, torch::kFloat32).clone().unsqueeze(0);
}

torch::Tensor faces_of(const MatX3i& f) {
  return torch::from_blob(const_cast<int*>(f.data()), {f.rows(), 3}, torch::kInt32).to(torch::kInt64);
}

torch::Tensor grey_of(const Image& image) {  // (1,H,W) in [0,1], the first channel
  torch::Tensor out = torch::zeros({1, image.height, image.width});
  auto a = out.accessor<float, 3>();
  for (int y = 0; y < image.height; ++y) {
    for (int x = 0; x < image.width; ++x) a[0][y][x] = image.at(x, y)[0] / 255.0f;
  }
  return out;
}

struct Scene {
  geometry::TriangleMesh mesh;
  render::Camera camera;
};

Scene box_scene(int width, int height) {
  Scene s;
  s.mesh = geometry::make_box(Eigen::Vector3f::Zero(), Eigen::Vector3f(0.6f, 1.0f, 0.4f));
  render::CameraSettings settings;
  settings.width = width;
  settings.height = height;
  settings.azimuth_deg = 25;
  settings.elevation_deg = 10;
  s.camera = render::make_camera(s.mesh.vertices, settings);
  return s;
}

TEST(ShadingTerm, VertexNormalsOfASpherePointOutwards) {
  const geometry::TriangleMesh sphere = geometry::make_uv_sphere(Eigen::Vector3f(0.1f, 0.2f, 0.3f), 0.5f, 12, 16);
  const torch::Tensor v = tensor_of(sphere.vertices);
  const torch::Tensor n = vertex_normals(v, faces_of(sphere.faces))[0];
  const torch::Tensor radial = (v[0] - torch::tensor({0.1f, 0.2f, 0.3f})) / 0.5;
  EXPECT_LT((n.norm(2, -1) - 1).abs().max().item<double>(), 1e-5);
  EXPECT_GT((n * radial).sum(-1).min().item<double>(), 0.97);
}

// The slow reference is the conditioning renderer itself (render_shaded without
// supersampling): the term must see the mesh as the video shows it.
TEST(ShadingTerm, LambertRenderMatchesTheConditioningRenderAndIsTwoSided) {
  const geometry::TriangleMesh sphere = geometry::make_uv_sphere(Eigen::Vector3f::Zero(), 0.5f, 24, 32);
  render::CameraSettings settings;
  settings.width = 64;
  settings.height = 80;
  const render::Camera camera = render::make_camera(sphere.vertices, settings);
  render::ShadeOptions shade;
  shade.supersample = 1;
  const torch::Tensor reference = grey_of(render::render_shaded(sphere.vertices, sphere.faces, camera, shade));
  const LambertRender r = render_lambert(tensor_of(sphere.vertices), faces_of(sphere.faces), camera, 80, 64, shade);
  const torch::Tensor covered = r.mask.to(torch::kFloat32);
  EXPECT_GT(covered.sum().item<double>(), 0.3 * 64 * 80);
  // The reference rounds to 8 bits.
  EXPECT_LT(((r.intensity - reference).abs() * covered).max().item<double>(), 1.5 / 255);
  EXPECT_LT(((reference - 1.0).abs() * (1 - covered)).max().item<double>(), 1e-6);  // white where empty
  // The tracker uses the mask as the silhouette term's hard render.
  EXPECT_TRUE(r.mask[0].equal(grey_of(render::render_mask(sphere.vertices, sphere.faces, camera))[0] > 0.5));
  // Inside out (faces flipped): the same image.
  MatX3i flipped = sphere.faces;
  flipped.col(1).swap(flipped.col(2));
  const LambertRender inside_out = render_lambert(tensor_of(sphere.vertices), faces_of(flipped), camera, 80, 64, shade);
  EXPECT_LT((inside_out.intensity - r.intensity).abs().max().item<double>(), 1e-5);
}

TEST(ShadingTerm, ZeroForTheMeshItselfAndLargerWhenItTurns) {
  const Scene s = box_scene(48, 64);
  render::ShadeOptions shade;
  shade.supersample = 1;
  const torch::Tensor observed = grey_of(render::render_shaded(s.mesh.vertices, s.mesh.faces, s.camera, shade));
  const torch::Tensor silhouette = (observed < 0.999).to(torch::kFloat32);
  ShadingTermOptions o;
  o.shade = shade;
  const torch::Tensor v = tensor_of(s.mesh.vertices), f = faces_of(s.mesh.faces);
  const double at_truth = shading_loss(v, f, s.camera, observed, silhouette, o).item<double>();
  // Turned 15 degrees about the vertical: nearly the same silhouette, other shading.
  const torch::Tensor R = body::axis_angle_to_matrix(torch::tensor({{0.0f, 0.26f, 0.0f}}))[0];
  const double turned = shading_loss(torch::matmul(v, R.t()), f, s.camera, observed, silhouette, o).item<double>();
  std::printf("shading loss: %.2e at the truth, %.2e turned 15 degrees\n", at_truth, turned);
  EXPECT_LT(at_truth, 2e-3);
  EXPECT_GT(turned, 10 * at_truth + 0.01);
  // The gain fit absorbs an exposure change of the video.
  EXPECT_LT(shading_loss(v, f, s.camera, 0.7 * observed + 0.1, silhouette, o).item<double>(), 2e-3);
  // Nothing inside: zero, not NaN.
  EXPECT_EQ(shading_loss(v, f, s.camera, observed, torch::zeros_like(silhouette), o).item<double>(), 0.0);
}

TEST(ShadingTerm, GradientMatchesFiniteDifferences) {
  const Scene s = box_scene(24, 32);
  render::ShadeOptions shade;
  shade.supersample = 1;
  const torch::Tensor observed = grey_of(render::render_shaded(s.mesh.vertices, s.mesh.faces, s.camera, shade));
  ShadingTermOptions o;
  o.shade = shade;
  o.fit_gain = false;  // the fitted gain carries no gradient by design
  const torch::Tensor f = faces_of(s.mesh.faces);
  // A turned box (float64) against the render of the straight one: every residual non-zero.
  const torch::Tensor R = body::axis_angle_to_matrix(torch::tensor({{0.05, 0.2, 0.0}}, torch::kFloat64))[0];
  const torch::Tensor v = torch::matmul(tensor_of(s.mesh.vertices).to(torch::kFloat64), R.t()).requires_grad_(true);
  const torch::Tensor obs = observed.to(torch::kFloat64), sil = (observed < 0.999).to(torch::kFloat64);
  expect_gradient_matches_finite_differences([&](const torch::Tensor& x) { return shading_loss(x, f, s.camera, obs, sil, o); },
                                             v);
}

}  // namespace
}  // namespace atu::fit
