#include "atu/render/soft_silhouette.h"

#include <gtest/gtest.h>

#include "atu/core/error.h"
#include "atu/geometry/primitives.h"
#include "atu/render/project.h"

namespace atu::render {
namespace {

// Slow reference, pure libtorch over every (face, pixel) pair.
torch::Tensor reference_alpha(const torch::Tensor& pixels, const torch::Tensor& valid, const torch::Tensor& faces, int h, int w,
                              double sigma, double epsilon) {
  const auto o = pixels.options();
  const torch::Tensor ys = torch::arange(h, o) + 0.5, xs = torch::arange(w, o) + 0.5;
  const auto grid = torch::meshgrid({ys, xs}, "ij");
  const torch::Tensor q = torch::stack({grid[1].reshape(-1), grid[0].reshape(-1)}, 1);  // (N,2)
  const double band2 = sigma * std::log(1.0 / epsilon - 1.0);
  std::vector<torch::Tensor> out;
  for (int64_t b = 0; b < pixels.size(0); ++b) {
    const torch::Tensor fv = pixels[b].index_select(0, faces.reshape(-1)).reshape({-1, 3, 2});  // (F,3,2)
    const torch::Tensor face_valid = valid[b].index_select(0, faces.reshape(-1)).reshape({-1, 3}).all(1);
    std::vector<torch::Tensor> d2s, crosses;
    for (int k = 0; k < 3; ++k) {
      const torch::Tensor a = fv.select(1, k), e = fv.select(1, (k + 1) % 3) - a;  // (F,2)
      const torch::Tensor ap = q.unsqueeze(0) - a.unsqueeze(1);                     // (F,N,2)
      const torch::Tensor len2 = (e * e).sum(1, true);
      const torch::Tensor t = ((ap * e.unsqueeze(1)).sum(2) / torch::where(len2 > 0, len2, torch::ones_like(len2))).clamp(0, 1);
      const torch::Tensor diff = ap - t.unsqueeze(2) * e.unsqueeze(1);
      d2s.push_back((diff * diff).sum(2));
      crosses.push_back(e.select(1, 0).unsqueeze(1) * ap.select(2, 1) - e.select(1, 1).unsqueeze(1) * ap.select(2, 0));
    }
    const torch::Tensor d2 = std::get<0>(torch::stack(d2s, 0).min(0));
    const torch::Tensor e0 = fv.select(1, 1) - fv.select(1, 0), e2 = fv.select(1, 2) - fv.select(1, 0);
    const torch::Tensor area = (e0.select(1, 0) * e2.select(1, 1) - e0.select(1, 1) * e2.select(1, 0)).unsqueeze(1);
    const torch::Tensor c = torch::stack(crosses, 0);
    const torch::Tensor inside = ((area > 0) & (c >= 0).all(0)) | ((area < 0) & (c <= 0).all(0));
    const torch::Tensor d = torch::where(inside, -d2, d2);
    torch::Tensor p = torch::sigmoid(-d / sigma);
    p = torch::where((d <= band2) & face_valid.unsqueeze(1), p, torch::zeros_like(p));
    out.push_back((1 - (1 - p).prod(0)).reshape({h, w}));
  }
  return torch::stack(out, 0);
}

struct Scene {
  torch::Tensor vertices;  // (B,V,3)
  torch::Tensor faces;     // (F,3)
  std::vector<Camera> cameras;
};

Scene sphere_scene(int b, int w, int h, torch::Dtype dtype, int rings = 6, int segments = 8) {
  const geometry::TriangleMesh s = geometry::make_uv_sphere({0, 0, 0}, 0.5f, rings, segments);
  Scene scene;
  torch::Tensor v = torch::from_blob(const_cast<float*>(s.vertices.data()), {s.num_vertices(), 3}).to(dtype);
  std::vector<torch::Tensor> batch;
  for (int i = 0; i < b; ++i) batch.push_back(v * (1 + 0.1 * i) + 0.05 * i);
  scene.vertices = torch::stack(batch, 0);
  scene.faces = torch::from_blob(const_cast<int*>(s.faces.data()), {s.num_faces(), 3}, torch::kInt32).to(torch::kInt64);
  for (int i = 0; i < b; ++i) scene.cameras.push_back(orbit_camera(20.0f * i, 10, 2.5f, 40, w, h));
  return scene;
}

TEST(SoftSilhouette, KernelMatchesTheLibtorchReference) {
  for (auto [w, h] : {std::pair{37, 29}, std::pair{24, 40}}) {
    Scene s = sphere_scene(2, w, h, torch::kFloat64);
    const Projected p = project_vertices(s.vertices, s.cameras);
    const torch::Tensor valid = p.depth > 1e-3;
    torch::Tensor pix_kernel = p.pixels.detach().clone().requires_grad_(true);
    torch::Tensor pix_ref = p.pixels.detach().clone().requires_grad_(true);
    const torch::Tensor a = soft_silhouette_2d(pix_kernel, valid, s.faces, h, w, 3.7, 1e-4);
    const torch::Tensor r = reference_alpha(pix_ref, valid, s.faces, h, w, 3.7, 1e-4);
    EXPECT_LT((a - r).abs().max().item<double>(), 1e-5);
    EXPECT_GT(a.max().item<double>(), 0.99);
    const torch::Tensor weights = torch::rand_like(a);
    (a * weights).sum().backward();
    (r * weights).sum().backward();
    EXPECT_LT((pix_kernel.grad() - pix_ref.grad()).abs().max().item<double>(), 1e-5);
    // And in float32, through the lane code (widths 37 and 24: the last window of a row is
    // shifted back; 24 is three AVX2 windows).
    torch::Tensor pix32 = p.pixels.detach().to(torch::kFloat32).requires_grad_(true);
    const torch::Tensor a32 = soft_silhouette_2d(pix32, valid, s.faces, h, w, 3.7, 1e-4);
    EXPECT_LT((a32.to(torch::kFloat64) - r.detach()).abs().max().item<double>(), 1e-5);
    (a32 * weights.to(torch::kFloat32)).sum().backward();
    const torch::Tensor g32 = pix32.grad().to(torch::kFloat64);
    EXPECT_LT(((g32 - pix_ref.grad()).norm() / pix_ref.grad().norm()).item<double>(), 1e-5);
  }
}

// A dense sphere (small faces, as a body mesh's: spans of a few lane widths) in float32.
struct DenseScene {
  torch::Tensor pixels, valid, faces;
};

DenseScene dense_scene(int w, int h) {
  Scene s = sphere_scene(2, w, h, torch::kFloat32, 60, 90);
  const Projected p = project_vertices(s.vertices, s.cameras);
  return {p.pixels.contiguous(), p.depth > 1e-3, s.faces};
}

TEST(SoftSilhouette, EveryInstructionSetGivesTheSameSilhouette) {
  using kernels::Simd;
  std::vector<Simd> sets = {Simd::kScalar, Simd::kSse2};
  if (kernels::widest_simd() == Simd::kAvx2) {
    sets.push_back(Simd::kAvx2);
  } else {
    std::printf("this CPU has no AVX2: its path is not checked\n");
  }
  for (auto [w, h] : {std::pair{96, 160}, std::pair{61, 50}, std::pair{6, 40}, std::pair{3, 20}}) {
    const DenseScene s = dense_scene(w, h);
    const auto scalar = kernels::soft_silhouette_forward_cpu(s.pixels, s.valid, s.faces, h, w, 3.7, 1e-4, {}, Simd::kScalar);
    const torch::Tensor grad_alpha = torch::rand_like(scalar[0]);
    const torch::Tensor scalar_grad =
        kernels::soft_silhouette_backward_cpu(grad_alpha, scalar[1], s.pixels, s.valid, s.faces, 3.7, 1e-4, Simd::kScalar);
    ASSERT_GT(scalar[0].max().item<float>(), 0.99f);
    ASSERT_GT(scalar_grad.norm().item<float>(), 0.0f);
    torch::Tensor first_lanes;
    for (Simd simd : sets) {
      SCOPED_TRACE(::testing::Message() << w << "x" << h << " instruction set " << static_cast<int>(simd));
      const auto out = kernels::soft_silhouette_forward_cpu(s.pixels, s.valid, s.faces, h, w, 3.7, 1e-4, {}, simd);
      // The scalar loops' std::exp against the lanes' polynomial: float32 round-off.
      EXPECT_LT((out[0] - scalar[0]).abs().max().item<float>(), 2e-6f);
      const torch::Tensor grad =
          kernels::soft_silhouette_backward_cpu(grad_alpha, out[1], s.pixels, s.valid, s.faces, 3.7, 1e-4, simd);
      EXPECT_LT(((grad - scalar_grad).norm() / scalar_grad.norm()).item<float>(), 1e-5f);
      if (simd == Simd::kScalar) continue;
      // Both lane widths do the same arithmetic per pixel: the forward pass agrees to the bit
      // (and the narrow images, where AVX2 falls back to SSE2 or both to scalar, trivially).
      if (!first_lanes.defined()) {
        first_lanes = out[0];
      } else {
        EXPECT_TRUE(torch::equal(out[0], first_lanes));
      }
    }
  }
}

// Asking for some pixels only (as the tracker's debiased term does: where the hard render and
// the mask disagree) gives those pixels' alpha and the gradient through them to the bit, in
// every instruction set, while the faces that reach none of them are left out.
TEST(SoftSilhouette, NeededPixelsAreExactAndTheOthersLeftOut) {
  using kernels::Simd;
  std::vector<Simd> sets = {Simd::kScalar, Simd::kSse2};
  if (kernels::widest_simd() == Simd::kAvx2) sets.push_back(Simd::kAvx2);
  for (auto [w, h] : {std::pair{96, 160}, std::pair{61, 50}}) {
    const DenseScene s = dense_scene(w, h);
    const torch::Tensor full = kernels::soft_silhouette_forward_cpu(s.pixels, s.valid, s.faces, h, w, 3.7, 1e-4)[0];
    // A ring along the outline, and a few scattered pixels inside and outside.
    torch::manual_seed(3);
    const torch::Tensor needed = ((full > 0.05) & (full < 0.9999)) | (torch::rand_like(full) < 0.02);
    ASSERT_GT(needed.sum().item<int64_t>(), 50);
    ASSERT_LT(needed.to(torch::kFloat32).mean().item<float>(), 0.5f);
    const torch::Tensor grad_alpha = torch::rand_like(full) * needed;
    for (Simd simd : sets) {
      SCOPED_TRACE(::testing::Message() << w << "x" << h << " instruction set " << static_cast<int>(simd));
      const auto all = kernels::soft_silhouette_forward_cpu(s.pixels, s.valid, s.faces, h, w, 3.7, 1e-4, {}, simd);
      const auto some = kernels::soft_silhouette_forward_cpu(s.pixels, s.valid, s.faces, h, w, 3.7, 1e-4, needed, simd);
      EXPECT_TRUE(torch::equal(some[0], all[0] * needed));
      EXPECT_TRUE(torch::equal(some[1], all[1] * needed));
      const torch::Tensor grad_all =
          kernels::soft_silhouette_backward_cpu(grad_alpha, all[1], s.pixels, s.valid, s.faces, 3.7, 1e-4, simd);
      const torch::Tensor grad_some =
          kernels::soft_silhouette_backward_cpu(grad_alpha, some[1], s.pixels, s.valid, s.faces, 3.7, 1e-4, simd);
      ASSERT_GT(grad_all.norm().item<float>(), 0.0f);
      EXPECT_TRUE(torch::equal(grad_some, grad_all));
    }
    // Through autograd: no gradient from the pixels left out.
    torch::Tensor pix = s.pixels.clone().requires_grad_(true), pix_all = s.pixels.clone().requires_grad_(true);
    const torch::Tensor weights = torch::rand_like(full);
    (soft_silhouette_2d(pix, s.valid, s.faces, h, w, 3.7, 1e-4, needed) * weights).sum().backward();
    (soft_silhouette_2d(pix_all, s.valid, s.faces, h, w, 3.7, 1e-4) * weights * needed).sum().backward();
    EXPECT_TRUE(torch::equal(pix.grad(), pix_all.grad()));
    EXPECT_THROW(soft_silhouette_2d(pix, s.valid, s.faces, h, w, 3.7, 1e-4, needed.to(torch::kFloat32)), Error);
    EXPECT_THROW(soft_silhouette_2d(pix, s.valid, s.faces, h + 1, w, 3.7, 1e-4, needed), Error);
  }
}

TEST(SoftSilhouette, GradientsMatchFiniteDifferences) {
  // Double precision, a small sphere, tiny epsilon so that the band cut-off adds no jumps.
  Scene s = sphere_scene(1, 20, 18, torch::kFloat64, 4, 6);
  SoftSilhouetteOptions options;
  options.sigma = 2.0;
  options.epsilon = 1e-12;
  torch::Tensor v = s.vertices.clone().requires_grad_(true);
  const torch::Tensor weights = torch::rand({1, 18, 20}, torch::kFloat64);
  auto loss = [&](const torch::Tensor& x) { return (soft_silhouette(x, s.faces, s.cameras, 18, 20, options) * weights).sum(); };
  const torch::Tensor g = torch::autograd::grad({loss(v)}, {v})[0];
  torch::Tensor fd = torch::zeros_like(g);
  const double step = 1e-6;
  for (int64_t i = 0; i < v.numel(); ++i) {
    torch::Tensor plus = s.vertices.clone(), minus = s.vertices.clone();
    plus.view({-1})[i] += step;
    minus.view({-1})[i] -= step;
    fd.view({-1})[i] = (loss(plus).item<double>() - loss(minus).item<double>()) / (2 * step);
  }
  const double relative = ((g - fd).norm() / fd.norm()).item<double>();
  std::printf("soft silhouette: relative error vs finite differences %.2e\n", relative);
  EXPECT_LT(relative, 1e-3);
  EXPECT_GT(fd.norm().item<double>(), 1e-3);  // the check is not vacuous
}

TEST(SoftSilhouette, EdgeCasesStayFinite) {
  // Faces behind the camera and crossing its near plane, a degenerate face, B = 1 and 8,
  // non-square sizes that are not multiples of 8.
  torch::Tensor v = torch::tensor({{-1.0, -1.0, -2.0}, {1.0, -1.0, -2.0}, {0.0, 1.0, -2.0},  // behind
                                   {-1.0, 0.5, -1.0}, {1.0, 0.5, 3.0}, {0.0, 1.5, 3.0},     // crossing
                                   {0.0, 0.0, 3.0}, {0.2, 0.2, 3.0}, {0.4, 0.4, 3.0},       // degenerate
                                   {-0.5, -0.5, 3.0}, {0.5, -0.5, 3.0}, {0.0, 0.3, 3.0}},   // normal
                                  torch::kFloat32)
                        .unsqueeze(0);
  const torch::Tensor f = torch::arange(12, torch::kInt64).reshape({4, 3});
  for (int b : {1, 8}) {
    torch::Tensor batch = v.expand({b, 12, 3}).clone().requires_grad_(true);
    const Camera cam = look_at({0, 0, 0}, {0, 0, 1}, {0, -1, 0}, 60, 45, 31);
    const torch::Tensor a = soft_silhouette(batch, f, {cam}, 31, 45);
    EXPECT_EQ(a.size(0), b);
    EXPECT_FALSE(torch::isnan(a).any().item<bool>());
    EXPECT_GT(a.max().item<float>(), 0.5f);  // the normal face shows
    a.sum().backward();
    EXPECT_TRUE(torch::isfinite(batch.grad()).all().item<bool>());
  }
  // Entirely off-screen: nothing drawn, zero gradient.
  torch::Tensor far = (v + torch::tensor({50.0f, 0.0f, 0.0f})).requires_grad_(true);
  const Camera cam = look_at({0, 0, 0}, {0, 0, 1}, {0, -1, 0}, 60, 16, 16);
  const torch::Tensor a = soft_silhouette(far, f, {cam}, 16, 16);
  EXPECT_EQ(a.abs().max().item<float>(), 0.0f);
  a.sum().backward();
  EXPECT_EQ(far.grad().abs().max().item<float>(), 0.0f);
}

TEST(SoftSilhouette, OptimisingRotationAndTranslationRecoversThePose) {
  // An elongated box (no rotational symmetry) offset by a translation and a rotation.
  const geometry::TriangleMesh box = geometry::make_uv_sphere({0, 0, 0}, 0.5f, 10, 14);
  torch::Tensor v = torch::from_blob(const_cast<float*>(box.vertices.data()), {box.num_vertices(), 3}).clone();
  v = v * torch::tensor({0.5f, 1.2f, 0.35f});  // an ellipsoid
  v.select(1, 0) += 0.15f * v.select(1, 1).square();  // bent, so that rotations are visible
  const torch::Tensor f = torch::from_blob(const_cast<int*>(box.faces.data()), {box.num_faces(), 3}, torch::kInt32).to(torch::kInt64);
  const int w = 80, h = 96;
  const Camera cam = orbit_camera(0, 0, 3.2f, 40, w, h);
  auto rodrigues = [](const torch::Tensor& aa) {
    const torch::Tensor theta = (aa.square().sum() + 1e-12).sqrt();
    const torch::Tensor k = aa / theta;
    const torch::Tensor z = torch::zeros({}, aa.options());
    const torch::Tensor kx = torch::stack({z, -k[2], k[1], k[2], z, -k[0], -k[1], k[0], z}).reshape({3, 3});
    return torch::eye(3) + theta.sin() * kx + (1 - theta.cos()) * torch::matmul(kx, kx);
  };
  auto posed = [&](const torch::Tensor& aa, const torch::Tensor& t) { return (torch::matmul(v, rodrigues(aa).t()) + t).unsqueeze(0); };
  SoftSilhouetteOptions options;
  options.sigma = 2.0;
  const torch::Tensor target = soft_silhouette(posed(torch::zeros({3}), torch::zeros({3})), f, {cam}, h, w, options).detach();
  torch::Tensor aa = torch::tensor({0.15f, -0.2f, 0.25f}).requires_grad_(true);
  torch::Tensor t = torch::tensor({0.15f, -0.1f, 0.2f}).requires_grad_(true);
  torch::optim::Adam adam({aa, t}, torch::optim::AdamOptions(0.02));
  for (int it = 0; it < 250; ++it) {
    adam.zero_grad();
    const torch::Tensor a = soft_silhouette(posed(aa, t), f, {cam}, h, w, options).clamp(1e-6, 1 - 1e-6);
    const torch::Tensor loss = torch::binary_cross_entropy(a, target);
    loss.backward();
    adam.step();
  }
  const torch::Tensor final = soft_silhouette(posed(aa.detach(), t.detach()), f, {cam}, h, w, options) > 0.5;
  const torch::Tensor truth = target > 0.5;
  const double iou = (final & truth).sum().item<double>() / (final | truth).sum().item<double>();
  std::printf("silhouette fit IoU %.4f\n", iou);
  EXPECT_GE(iou, 0.98) << "rotation " << aa << " translation " << t;
}

}  // namespace
}  // namespace atu::render
