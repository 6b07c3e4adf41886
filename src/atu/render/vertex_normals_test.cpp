#include "atu/render/vertex_normals.h"

#include <gtest/gtest.h>

#include "atu/core/error.h"
#include "atu/geometry/primitives.h"

namespace atu::render {
namespace {

// The slow reference: the same sum in libtorch ops (what the tracker ran before the kernel).
torch::Tensor reference_normals(const torch::Tensor& vertices, const torch::Tensor& faces) {
  const torch::Tensor i0 = faces.select(1, 0), i1 = faces.select(1, 1), i2 = faces.select(1, 2);
  const torch::Tensor v0 = vertices.index_select(1, i0), v1 = vertices.index_select(1, i1), v2 = vertices.index_select(1, i2);
  const torch::Tensor face_normals = torch::cross(v1 - v0, v2 - v0, -1);
  const torch::Tensor n = torch::zeros_like(vertices).index_add(1, i0, face_normals).index_add(1, i1, face_normals).index_add(1, i2, face_normals);
  return n / n.norm(2, -1, true).clamp_min(1e-12);
}

// A batch of two bumpy spheres (so that the normals are not radial) and an unused vertex
// (its normal: the clamp's zero).
struct Meshes {
  torch::Tensor vertices;  // (2,V+1,3) float64
  torch::Tensor faces;     // (F,3) int64
};

Meshes bumpy_spheres() {
  const geometry::TriangleMesh s = geometry::make_uv_sphere(Eigen::Vector3f(0.1f, -0.2f, 0.3f), 0.5f, 6, 8);
  const torch::Tensor v = torch::from_blob(const_cast<float*>(s.vertices.data()), {s.vertices.rows(), 3}, torch::kFloat32).to(torch::kFloat64);
  const torch::Tensor bumpy = v + 0.05 * torch::sin(7.0 * v.roll(1, 1));
  Meshes m;
  m.vertices = torch::cat({torch::stack({bumpy, 1.3 * bumpy.flip(1)}), torch::full({2, 1, 3}, 0.25, torch::kFloat64)}, 1);
  m.faces = torch::from_blob(const_cast<int*>(s.faces.data()), {s.faces.rows(), 3}, torch::kInt32).to(torch::kInt64);
  return m;
}

TEST(VertexNormals, MatchTheLibtorchReferenceForwardAndBackward) {
  const Meshes m = bumpy_spheres();
  const torch::Tensor weights = torch::sin(torch::arange(m.vertices.numel(), torch::kFloat64)).view(m.vertices.sizes());
  for (const auto dtype : {torch::kFloat64, torch::kFloat32}) {
    const double tolerance = dtype == torch::kFloat64 ? 1e-12 : 2e-5;
    const torch::Tensor a = m.vertices.to(dtype).clone().requires_grad_(true), b = m.vertices.to(dtype).clone().requires_grad_(true);
    const torch::Tensor fast = vertex_normals(a, m.faces), slow = reference_normals(b, m.faces);
    EXPECT_EQ(fast.scalar_type(), dtype);
    EXPECT_LT((fast - slow).abs().max().item<double>(), tolerance);
    (fast * weights.to(dtype)).sum().backward();
    (slow * weights.to(dtype)).sum().backward();
    EXPECT_LT((a.grad() - b.grad()).abs().max().item<double>(), tolerance * b.grad().abs().max().item<double>());
  }
  // The unused vertex: no faces, normal and gradient zero.
  const torch::Tensor n = vertex_normals(m.vertices, m.faces);
  EXPECT_EQ(n[0][-1].abs().sum().item<double>(), 0.0);
}

TEST(VertexNormals, GradientMatchesFiniteDifferences) {
  const Meshes m = bumpy_spheres();
  const torch::Tensor weights = torch::cos(torch::arange(m.vertices.numel(), torch::kFloat64)).view(m.vertices.sizes());
  const auto loss = [&](const torch::Tensor& v) { return (vertex_normals(v, m.faces) * weights).sum(); };
  const torch::Tensor p = m.vertices.clone().requires_grad_(true);
  loss(p).backward();
  const torch::Tensor analytic = p.grad().clone();
  torch::NoGradGuard no_grad;
  double worst = 0;
  for (int64_t i = 0; i < p.numel(); i += 3) {  // every third coordinate: the test stays quick
    torch::Tensor plus = p.detach().clone(), minus = p.detach().clone();
    plus.view(-1)[i] += 1e-6;
    minus.view(-1)[i] -= 1e-6;
    const double numeric = (loss(plus) - loss(minus)).item<double>() / 2e-6;
    const double error = std::abs(analytic.view(-1)[i].item<double>() - numeric);
    worst = std::max(worst, error / (1e-6 + std::abs(numeric)));
    EXPECT_NEAR(analytic.view(-1)[i].item<double>(), numeric, 1e-6 + 1e-5 * std::abs(numeric)) << i;
  }
  std::printf("vertex normals: worst relative error vs finite differences %.2e\n", worst);
}

TEST(VertexNormals, BadInputIsATypedError) {
  const Meshes m = bumpy_spheres();
  EXPECT_THROW(vertex_normals(m.vertices[0], m.faces), Error);                         // (V,3)
  EXPECT_THROW(vertex_normals(m.vertices.to(torch::kInt64), m.faces), Error);          // integers
  EXPECT_THROW(vertex_normals(m.vertices, m.faces.to(torch::kInt32)), Error);          // int32 faces
  EXPECT_THROW(vertex_normals(m.vertices.slice(1, 0, 10), m.faces), Error);            // faces past the vertices
}

}  // namespace
}  // namespace atu::render
