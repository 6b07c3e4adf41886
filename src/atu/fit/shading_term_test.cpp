#include "atu/fit/shading_term.h"

#include <algorithm>

#include <gtest/gtest.h>

#include "atu/body/default_body.h"
#include "atu/body/rotation.h"
#include "atu/core/error.h"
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

// The box in the conditioning look without supersampling, its silhouette, and the term's
// options with that look.
struct ShadedBox {
  Scene scene;
  torch::Tensor observed, silhouette;  // (1,64,48)
  ShadingTermOptions options;
};

ShadedBox shaded_box() {
  ShadedBox b;
  b.scene = box_scene(48, 64);
  b.options.shade.supersample = 1;
  b.observed = grey_of(render::render_shaded(b.scene.mesh.vertices, b.scene.mesh.faces, b.scene.camera, b.options.shade));
  b.silhouette = (b.observed < 0.999).to(torch::kFloat32);
  return b;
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
  const ShadedBox box = shaded_box();
  const Scene& s = box.scene;
  const torch::Tensor &observed = box.observed, &silhouette = box.silhouette;
  const ShadingTermOptions& o = box.options;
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

// Vertex weights scale each pixel's residual: ones change nothing, the top half's vertices
// weighted 3 count the pixels they cover three times, and the intensity is the unweighted one.
TEST(ShadingTerm, VertexWeightsScaleThePixelsTheyCover) {
  const ShadedBox box = shaded_box();
  const render::Camera& camera = box.scene.camera;
  const render::ShadeOptions& shade = box.options.shade;
  const torch::Tensor f = faces_of(box.scene.mesh.faces);
  const torch::Tensor R = body::axis_angle_to_matrix(torch::tensor({{0.0f, 0.26f, 0.0f}}))[0];
  const torch::Tensor turned = torch::matmul(tensor_of(box.scene.mesh.vertices), R.t());
  const int64_t V = turned.size(1);
  const LambertRender plain = render_lambert(turned, f, camera, 64, 48, shade);
  const LambertRender ones = render_lambert(turned, f, camera, 64, 48, shade, torch::ones({V}));
  EXPECT_FALSE(plain.weight.defined());
  EXPECT_TRUE(torch::equal(plain.intensity, ones.intensity));
  const auto loss = [&](const LambertRender& r) {
    return shading_loss(r, box.observed, box.silhouette, box.options).item<double>();
  };
  const double unweighted = loss(plain);
  EXPECT_NEAR(loss(ones), unweighted, 1e-7 + 1e-6 * unweighted);
  EXPECT_NEAR(loss(render_lambert(turned, f, camera, 64, 48, shade, torch::full({V}, 3.0f))), 3 * unweighted,
              1e-6 + 1e-5 * unweighted);
  // The box's upper vertices (y > 0) weighted 3: every weight between 1 and 3, the top's pixels 3.
  const torch::Tensor upper = (turned[0].select(1, 1) > 0).to(torch::kFloat32);
  const LambertRender half = render_lambert(turned, f, camera, 64, 48, shade, 1 + 2 * upper);
  const torch::Tensor w = half.weight.masked_select(half.mask);
  EXPECT_GE(w.min().item<double>(), 1 - 1e-5);
  EXPECT_LE(w.max().item<double>(), 3 + 1e-5);
  EXPECT_NEAR(w.max().item<double>(), 3, 1e-3);
  const double weighted = loss(half);
  EXPECT_GT(weighted, unweighted);
  EXPECT_LT(weighted, 3 * unweighted);
}

// On the default body bound to itself (each vertex on a face of its own, one-hot): the soles
// weigh the legs' weight, the head 1, and a weight of 1 leaves every vertex at 1.
TEST(ShadingTerm, LegWeightsFollowTheSkinningToTheHips) {
  const body::BodyModelData body = body::default_body();
  Binding self;
  self.face.assign(body.num_vertices(), -1);
  self.barycentric = MatX3f::Zero(body.num_vertices(), 3);
  for (int f = 0; f < body.faces.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int v = body.faces(f, k);
      if (self.face[v] >= 0) continue;
      self.face[v] = f;
      self.barycentric(v, k) = 1;
    }
  }
  self.offset.assign(body.num_vertices(), 0.0f);
  ASSERT_TRUE(std::all_of(self.face.begin(), self.face.end(), [](int f) { return f >= 0; }));
  const torch::Tensor w = leg_shading_weights(body, self, 4.0);
  ASSERT_EQ(w.size(0), body.num_vertices());
  Eigen::Index lowest = 0, highest = 0;
  body.template_vertices.col(1).minCoeff(&lowest);
  body.template_vertices.col(1).maxCoeff(&highest);
  EXPECT_NEAR(w[lowest].item<double>(), 4.0, 1e-5);
  EXPECT_NEAR(w[highest].item<double>(), 1.0, 1e-5);
  EXPECT_GE(w.min().item<double>(), 1 - 1e-5);
  EXPECT_LE(w.max().item<double>(), 4 + 1e-5);
  const double legs = (w > 2.5).to(torch::kFloat32).mean().item<double>();
  std::printf("default body: %.0f%% of the vertices weigh more than 2.5\n", 100 * legs);
  EXPECT_GT(legs, 0.15);
  EXPECT_LT(legs, 0.5);
  EXPECT_LT((leg_shading_weights(body, self, 1.0) - 1).abs().max().item<double>(), 1e-6);
  EXPECT_THROW(leg_shading_weights(body, self, -1.0), Error);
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
