#include "atu/fit/shading_term.h"

#include <algorithm>

#include <gtest/gtest.h>

#include "atu/body/default_body.h"
#include "atu/body/rotation.h"
#include "atu/core/error.h"
#include "atu/fit/finite_differences_testing.h"
#include "atu/geometry/primitives.h"
#include "atu/render/shade.h"
#include "atu/render/vertex_normals.h"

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
  const torch::Tensor n = render::vertex_normals(v, faces_of(sphere.faces))[0];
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
  const LambertRender r = render_lambert(tensor_of(sphere.vertices), faces_of(sphere.faces), camera, 80, 64, ShadingTermOptions{shade});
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
  const LambertRender inside_out = render_lambert(tensor_of(sphere.vertices), faces_of(flipped), camera, 80, 64, ShadingTermOptions{shade});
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
  const LambertRender plain = render_lambert(turned, f, camera, 64, 48, ShadingTermOptions{shade});
  const LambertRender ones = render_lambert(turned, f, camera, 64, 48, ShadingTermOptions{shade}, torch::ones({V}));
  EXPECT_FALSE(plain.weight.defined());
  EXPECT_TRUE(torch::equal(plain.intensity, ones.intensity));
  const auto loss = [&](const LambertRender& r) {
    return shading_loss(r, box.observed, box.silhouette, box.options).item<double>();
  };
  const double unweighted = loss(plain);
  EXPECT_NEAR(loss(ones), unweighted, 1e-7 + 1e-6 * unweighted);
  EXPECT_NEAR(loss(render_lambert(turned, f, camera, 64, 48, ShadingTermOptions{shade}, torch::full({V}, 3.0f))), 3 * unweighted,
              1e-6 + 1e-5 * unweighted);
  // The box's upper vertices (y > 0) weighted 3: every weight between 1 and 3, the top's pixels 3.
  const torch::Tensor upper = (turned[0].select(1, 1) > 0).to(torch::kFloat32);
  const LambertRender half = render_lambert(turned, f, camera, 64, 48, ShadingTermOptions{shade}, 1 + 2 * upper);
  const torch::Tensor w = half.weight.masked_select(half.mask);
  EXPECT_GE(w.min().item<double>(), 1 - 1e-5);
  EXPECT_LE(w.max().item<double>(), 3 + 1e-5);
  EXPECT_NEAR(w.max().item<double>(), 3, 1e-3);
  const double weighted = loss(half);
  EXPECT_GT(weighted, unweighted);
  EXPECT_LT(weighted, 3 * unweighted);
}

// A square 0.5 m in front of a plane that recedes 1 cm per pixel: its outline inside the
// plane is an occlusion edge, the plane's slope and its outline against the empty border are not.
TEST(ShadingTerm, OcclusionEdgesAreTheDepthStepsBetweenCoveredPixels) {
  const int64_t n = 20;
  torch::Tensor depth = 2 + 0.01 * torch::arange(n, torch::kFloat32).view({1, 1, n}).expand({1, n, n}).clone();
  depth.slice(1, 7, 13).slice(2, 7, 13).sub_(0.5);
  torch::Tensor covered = torch::ones({1, n, n}, torch::kBool);
  covered.slice(1, 0, 1).fill_(false);  // an empty top row
  const auto at = [](const torch::Tensor& w, int64_t y, int64_t x) { return w[0][y][x].item<double>(); };
  const torch::Tensor on_edges = occlusion_edge_weight(depth, covered, 0, 0.05);
  EXPECT_EQ(at(on_edges, 7, 7), 0.0);    // the square's corner
  EXPECT_EQ(at(on_edges, 6, 9), 0.0);    // the plane beside its top side
  EXPECT_EQ(at(on_edges, 10, 10), 1.0);  // the square's middle
  EXPECT_EQ(at(on_edges, 6, 6), 1.0);    // diagonal to the corner: no 4-neighbour across
  EXPECT_EQ(at(on_edges, 1, 10), 1.0);   // beside the empty row
  EXPECT_EQ(on_edges.numel() - on_edges.sum().item<double>(), 20 + 24);  // the square's outline and the plane's pixels beside it
  const torch::Tensor margin2 = occlusion_edge_weight(depth, covered, 2, 0.05);
  EXPECT_EQ(at(margin2, 5, 5), 0.0);  // two pixels from the plane's edge pixels (6, 7) and (7, 6)
  EXPECT_EQ(at(margin2, 4, 4), 1.0);  // three
  EXPECT_EQ(at(margin2, 10, 10), 0.0);  // the whole square lies within two pixels of its outline
  EXPECT_EQ(at(margin2, 3, 10), 1.0);
  EXPECT_EQ(at(margin2, 10, 3), 1.0);
  // A step below the threshold is no edge; with a threshold of 5 mm the plane's slope (1 cm per
  // pixel) is an edge everywhere.
  EXPECT_EQ(occlusion_edge_weight(depth, covered, 1, 0.6).min().item<double>(), 1.0);
  EXPECT_EQ(occlusion_edge_weight(depth, covered, 0, 0.005).slice(1, 1).max().item<double>(), 0.0);
  EXPECT_THROW(occlusion_edge_weight(depth, covered, -1, 0.05), Error);
  EXPECT_THROW(occlusion_edge_weight(depth, covered, 1, 0), Error);
}

// The slow reference: libtorch's shifted comparisons and max pool (what the tracker ran
// before the loops).
torch::Tensor reference_edge_weight(const torch::Tensor& depth, const torch::Tensor& covered, double margin, double step) {
  const torch::Tensor d = depth.to(torch::kFloat32);
  const torch::Tensor c = covered.to(torch::kBool);
  torch::Tensor edge = torch::zeros_like(c);
  for (const int64_t dim : {1, 2}) {
    const int64_t n = d.size(dim);
    const torch::Tensor pair = c.narrow(dim, 0, n - 1) & c.narrow(dim, 1, n - 1) &
                               ((d.narrow(dim, 0, n - 1) - d.narrow(dim, 1, n - 1)).abs() > step);
    edge.narrow(dim, 0, n - 1).logical_or_(pair);
    edge.narrow(dim, 1, n - 1).logical_or_(pair);
  }
  const int64_t r = static_cast<int64_t>(margin);
  torch::Tensor near_edge = edge.to(torch::kFloat32);
  if (r > 0) near_edge = torch::max_pool2d(near_edge.unsqueeze(1), {2 * r + 1, 2 * r + 1}, {1, 1}, {r, r}).squeeze(1);
  return 1 - near_edge;
}

TEST(ShadingTerm, OcclusionEdgesMatchTheLibtorchReference) {
  torch::manual_seed(3);
  // Random depth steps on a non-square batch, a third of it empty; margins 0 to 3.
  const torch::Tensor depth = torch::rand({3, 17, 29}) + (torch::rand({3, 17, 29}) > 0.9).to(torch::kFloat32);
  const torch::Tensor covered = torch::rand({3, 17, 29}) > 0.33;
  for (const double margin : {0.0, 1.0, 2.5, 3.0}) {
    for (const double step : {0.05, 0.9}) {
      EXPECT_TRUE(torch::equal(occlusion_edge_weight(depth, covered, margin, step),
                               reference_edge_weight(depth, covered, margin, step)))
          << margin << " " << step;
    }
  }
  EXPECT_THROW(occlusion_edge_weight(depth, covered.slice(1, 1), 1, 0.05), Error);
}

// The libtorch expression lambert_intensity replaces (render_lambert's before it).
torch::Tensor reference_lambert(const torch::Tensor& image, const torch::Tensor& side, const torch::Tensor& covered,
                                const Eigen::Vector3f& l, float albedo, float ambient) {
  const torch::Tensor light = torch::tensor({l.x(), l.y(), l.z()}).to(image.scalar_type());
  const torch::Tensor n = image.slice(-1, 0, 3);
  const torch::Tensor lambert = torch::relu(side * (n * light).sum(-1) / n.norm(2, -1).clamp_min(1e-8));
  return albedo * (ambient + (1 - ambient) * lambert) * covered.to(image.scalar_type());
}

// Equal to the last bit, forward and backward, in float32 and float64: random normals of any
// length (some zero, some tiny), both sides, a third of the pixels empty, a fourth channel
// that gets no gradient.
TEST(ShadingTerm, LambertGreyMatchesTheLibtorchReference) {
  const Eigen::Vector3f light = Eigen::Vector3f(-0.35f, -0.45f, -1.0f).normalized();
  for (const auto dtype : {torch::kFloat32, torch::kFloat64}) {
    torch::manual_seed(5);
    torch::Tensor image = torch::randn({3, 17, 29, 4}, dtype) * torch::rand({3, 17, 29, 1}, dtype).pow(4);
    image.select(-1, 0).index_put_({0, 0}, 0.0);
    image.index_put_({1, 2, 3}, 0.0);
    image.index_put_({1, 2, 4}, 1e-9);
    const torch::Tensor side = torch::where(torch::rand({3, 17, 29}) > 0.5, 1.0, -1.0).to(dtype);
    const torch::Tensor covered = torch::rand({3, 17, 29}) > 0.33;
    const torch::Tensor weights = torch::randn({3, 17, 29}, dtype);
    const torch::Tensor a = image.clone().requires_grad_(true), b = image.clone().requires_grad_(true);
    const torch::Tensor fast = lambert_intensity(a, side, covered, light, 0.8f, 0.25f);
    const torch::Tensor slow = reference_lambert(b, side, covered, light, 0.8f, 0.25f);
    EXPECT_TRUE(torch::equal(fast, slow)) << dtype << " " << (fast - slow).abs().max().item<double>();
    (fast * weights).sum().backward();
    (slow * weights).sum().backward();
    EXPECT_TRUE(torch::equal(a.grad(), b.grad())) << dtype << " " << (a.grad() - b.grad()).abs().max().item<double>();
    EXPECT_TRUE(torch::all(a.grad().select(-1, 3) == 0).item<bool>());
  }
  const torch::Tensor image = torch::rand({1, 4, 5, 3});
  EXPECT_THROW(lambert_intensity(image, torch::ones({1, 4, 4}), torch::ones({1, 4, 5}, torch::kBool), {0, 0, 1}, 1, 0), Error);
  EXPECT_THROW(lambert_intensity(image.slice(-1, 0, 2), torch::ones({1, 4, 5}), torch::ones({1, 4, 5}, torch::kBool), {0, 0, 1}, 1, 0),
               Error);
  EXPECT_THROW(lambert_intensity(image, torch::ones({1, 4, 5}), torch::ones({1, 4, 5}), {0, 0, 1}, 1, 0), Error);
}

TEST(ShadingTerm, LambertGreyGradientMatchesFiniteDifferences) {
  torch::manual_seed(6);
  // Normals away from the kinks (relu at 0, the clamp): lengths 0.5 to 1.5, lit from the front.
  torch::Tensor image = torch::randn({2, 3, 4, 3}, torch::kFloat64);
  image = image / image.norm(2, -1, true) * (0.5 + torch::rand({2, 3, 4, 1}, torch::kFloat64));
  image.select(-1, 2).abs_().neg_();
  const torch::Tensor side = torch::ones({2, 3, 4}, torch::kFloat64);
  const torch::Tensor covered = torch::rand({2, 3, 4}) > 0.2;
  const torch::Tensor weights = torch::randn({2, 3, 4}, torch::kFloat64);
  const Eigen::Vector3f light = Eigen::Vector3f(-0.35f, -0.45f, -1.0f).normalized();
  expect_gradient_matches_finite_differences(
      [&](const torch::Tensor& x) { return (lambert_intensity(x, side, covered, light, 0.8f, 0.25f) * weights).sum(); },
      image.requires_grad_(true));
}

// A small box in front of a large one: the render's weight is 0 around the small box's outline
// inside the large one and 1 elsewhere, times the vertex weights; the intensity is unchanged.
TEST(ShadingTerm, RenderLeavesOutTheOcclusionEdgesAndKeepsTheVertexWeights) {
  const geometry::TriangleMesh both =
      geometry::concatenate(geometry::make_box(Eigen::Vector3f::Zero(), Eigen::Vector3f(1.0f, 1.0f, 0.2f)),
                            geometry::make_box(Eigen::Vector3f(0, 0, 0.5f), Eigen::Vector3f(0.3f, 0.3f, 0.2f)));
  const render::Camera camera = render::orbit_camera(0, 0, 3.0f, 40, 48, 48);  // on +Z, facing the near box
  const torch::Tensor v = tensor_of(both.vertices), f = faces_of(both.faces);
  ShadingTermOptions o;
  o.shade.supersample = 1;
  const LambertRender plain = render_lambert(v, f, camera, 48, 48, o);
  o.occlusion_margin = 1.0 / 48;  // one pixel
  const LambertRender edged = render_lambert(v, f, camera, 48, 48, o);
  ASSERT_TRUE(edged.weight.defined());
  EXPECT_TRUE(torch::equal(plain.intensity, edged.intensity));
  const Eigen::Vector2f centre = camera.project(camera.to_camera(Eigen::Vector3f(0, 0, 0.6f)));
  const Eigen::Vector2f corner = camera.project(camera.to_camera(Eigen::Vector3f(0.15f, 0.15f, 0.6f)));
  const Eigen::Vector2f far_face = camera.project(camera.to_camera(Eigen::Vector3f(0.33f, 0.33f, 0.1f)));
  const auto weight_at = [&](const Eigen::Vector2f& p) {
    return edged.weight[0][static_cast<int64_t>(p.y())][static_cast<int64_t>(p.x())].item<double>();
  };
  EXPECT_EQ(weight_at(centre), 1.0);
  EXPECT_EQ(weight_at(corner), 0.0);
  EXPECT_EQ(weight_at(far_face), 1.0);  // the large box's face away from the small one
  const double left_out = (edged.mask & (edged.weight == 0)).sum().item<double>();
  const double side_px = 2 * (corner.x() - centre.x());
  std::printf("%.0f pixels left out around a box of side %.1f pixels\n", left_out, side_px);
  EXPECT_GT(left_out, 2 * 4 * side_px);  // a band around the small box ...
  EXPECT_LT(left_out, 6 * 4 * side_px);  // ... a few pixels wide
  const LambertRender weighted = render_lambert(v, f, camera, 48, 48, o, torch::full({v.size(1)}, 2.0f));
  EXPECT_TRUE(torch::allclose(weighted.weight.masked_select(edged.mask), 2 * edged.weight.masked_select(edged.mask)));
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
