#include "atu/fit/binding.h"

#include <gtest/gtest.h>

#include "atu/body/body_model.h"
#include "atu/body/default_body.h"
#include "atu/core/error.h"
#include "atu/fit/finite_differences_testing.h"
#include "atu/geometry/subdivide.h"

namespace atu::fit {
namespace {

MatX3f vertices_of(const torch::Tensor& t) {
  const torch::Tensor c = t.contiguous();
  return Eigen::Map<const MatX3f>(c.data_ptr<float>(), c.size(0), 3);
}

TEST(Binding, IsExactAtRestAndCarriesTheMeshWithTheBody) {
  const body::BodyModel model(body::default_body());
  torch::NoGradGuard no_grad;
  const MatX3f rest = vertices_of(model.forward(model.zero_betas(1), model.zero_pose(1)).vertices[0]);
  geometry::TriangleMesh mesh{rest, model.data().faces};
  const geometry::TriangleMesh fine = geometry::subdivide_midpoint(mesh);
  // Lift the copy 5 mm off the body so offsets are not all zero.
  MatX3f lifted = fine.vertices;
  for (Eigen::Index v = 0; v < lifted.rows(); ++v) lifted(v, 2) += 0.005f;
  const Binding b = bind_mesh(lifted, fine.faces, rest, model.data().faces);
  EXPECT_EQ(b.face.size(), static_cast<size_t>(fine.vertices.rows()));
  EXPECT_EQ(b.filtered_distance, 0);
  EXPECT_LT((apply_binding(b, rest, model.data().faces) - lifted).cwiseAbs().maxCoeff(), 1e-5f);

  // Bend the body: the bound copy follows (compared with the subdivided posed body + lift
  // rotated with the surface, so only the vertices' own translation matters: a loose bound).
  torch::Tensor bent = model.zero_pose(1);
  bent[0][model.data().joint_index("left_knee")][0] = 1.0f;  // shin back 57 degrees
  bent[0][model.data().joint_index("right_shoulder")][2] = 0.5f;
  const MatX3f posed = vertices_of(model.forward(model.zero_betas(1), bent).vertices[0]);
  const MatX3f moved = apply_binding(b, posed, model.data().faces);
  const geometry::TriangleMesh posed_fine = geometry::subdivide_midpoint({posed, model.data().faces});
  const double mean = (moved - posed_fine.vertices).rowwise().norm().mean();
  EXPECT_LT(mean, 0.01);  // the 5 mm lift, turned with the surface, plus skinning differences
  // Differentiable in the body vertices.
  torch::Tensor body_t = torch::from_blob(const_cast<float*>(posed.data()), {1, posed.rows(), 3}).clone().requires_grad_(true);
  torch::AutoGradMode grad(true);
  apply_binding(b, body_t, model.data().faces).sum().backward();
  EXPECT_TRUE(body_t.grad().defined());
  EXPECT_GT(body_t.grad().abs().sum().item<float>(), 0.0f);
}


// The slow reference: the same sum in libtorch ops (what the tracker ran before the kernel).
torch::Tensor reference_binding(const Binding& binding, const torch::Tensor& body_vertices, const MatX3i& body_faces) {
  const BindingTensors t = binding_tensors(binding, body_faces, body_vertices.scalar_type());
  const int64_t V = t.corners.size(0);
  const torch::Tensor tri = body_vertices.index_select(1, t.corners.view(-1)).view({body_vertices.size(0), V, 3, 3});
  const torch::Tensor a = tri.select(2, 0), b = tri.select(2, 1), c = tri.select(2, 2);
  const torch::Tensor n = torch::cross(b - a, c - a, -1);
  const torch::Tensor unit = n / n.norm(2, -1, true).clamp_min(1e-12);
  return (tri * t.gamma.view({1, V, 3, 1})).sum(2) + unit * t.offset.view({1, V, 1});
}

// The default body's rest mesh, subdivided and lifted 5 mm off it, bound to it.
struct Bound {
  body::BodyModel model{body::default_body()};
  MatX3f rest;
  Binding binding;
};

const Bound& bound() {
  static const Bound b = [] {
    Bound b;
    torch::NoGradGuard no_grad;
    b.rest = vertices_of(b.model.forward(b.model.zero_betas(1), b.model.zero_pose(1)).vertices[0]);
    const geometry::TriangleMesh fine = geometry::subdivide_midpoint({b.rest, b.model.data().faces});
    MatX3f lifted = fine.vertices;
    for (Eigen::Index v = 0; v < lifted.rows(); ++v) lifted(v, 2) += 0.005f;
    b.binding = bind_mesh(lifted, fine.faces, b.rest, b.model.data().faces);
    return b;
  }();
  return b;
}

TEST(Binding, KernelMatchesTheLibtorchReferenceForwardAndBackward) {
  const Bound& b = bound();
  const MatX3i& faces = b.model.data().faces;
  const torch::Tensor rest = torch::from_blob(const_cast<float*>(b.rest.data()), {1, b.rest.rows(), 3}).to(torch::kFloat64);
  // Two bodies: the rest one and one bent out of shape.
  const torch::Tensor bodies = torch::cat({rest, rest + 0.02 * torch::sin(11.0 * rest.roll(1, 2))});
  const int64_t V = static_cast<int64_t>(b.binding.face.size());
  const torch::Tensor weights = torch::sin(torch::arange(2 * V * 3, torch::kFloat64)).view({2, V, 3});
  for (const auto dtype : {torch::kFloat64, torch::kFloat32}) {
    const double tolerance = dtype == torch::kFloat64 ? 1e-12 : 2e-5;
    const torch::Tensor x = bodies.to(dtype).clone().requires_grad_(true), y = bodies.to(dtype).clone().requires_grad_(true);
    const torch::Tensor fast = apply_binding(b.binding, x, faces), slow = reference_binding(b.binding, y, faces);
    EXPECT_EQ(fast.scalar_type(), dtype);
    EXPECT_LT((fast - slow).abs().max().item<double>(), tolerance);
    (fast * weights.to(dtype)).sum().backward();
    (slow * weights.to(dtype)).sum().backward();
    EXPECT_LT((x.grad() - y.grad()).abs().max().item<double>(), tolerance * y.grad().abs().max().item<double>());
  }
}

TEST(Binding, GradientMatchesFiniteDifferences) {
  // A small binding (two faces of a bent quad, four vertices off them) so that every
  // coordinate can be checked.
  MatX3f body(4, 3);
  body << 0, 0, 0, 1, 0, 0.2f, 0, 1, 0.1f, 1, 1, -0.3f;
  MatX3i faces(2, 3);
  faces << 0, 1, 2, 2, 1, 3;
  Binding binding;
  binding.face = {0, 1, 0, 1};
  binding.barycentric.resize(4, 3);
  binding.barycentric << 0.2f, 0.3f, 0.5f, 0.6f, 0.1f, 0.3f, 1.2f, -0.1f, -0.1f, 0.3f, 0.3f, 0.4f;
  binding.offset = {0.05f, -0.1f, 0.0f, 0.2f};
  const torch::Tensor weights = torch::cos(torch::arange(12, torch::kFloat64)).view({1, 4, 3});
  const torch::Tensor p =
      torch::from_blob(body.data(), {1, 4, 3}, torch::kFloat32).to(torch::kFloat64).requires_grad_(true);
  testing::expect_gradient_matches_finite_differences(
      [&](const torch::Tensor& v) { return (apply_binding(binding, v, faces) * weights).sum(); }, p);
  // A bad face index or body is a typed error.
  Binding bad = binding;
  bad.face[2] = 7;
  EXPECT_THROW(apply_binding(bad, p, faces), Error);
  EXPECT_THROW(apply_binding(binding, p[0], faces), Error);
}

}  // namespace
}  // namespace atu::fit
