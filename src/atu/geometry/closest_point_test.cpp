#include "atu/geometry/closest_point.h"

#include <gtest/gtest.h>

#include <random>

#include "atu/geometry/primitives.h"

namespace atu::geometry {
namespace {

TEST(ClosestPoint, MatchesBruteForceOverEveryFace) {
  const TriangleMesh mesh = make_uv_sphere(Eigen::Vector3f::Zero(), 0.5f, 12, 24);
  const ClosestPointQuery query(mesh.vertices, mesh.faces);
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  for (int trial = 0; trial < 300; ++trial) {
    const Eigen::Vector3f p(u(rng), u(rng), u(rng));
    float best = 1e30f;
    for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
      const Eigen::Vector3f q = closest_point_on_triangle(p, mesh.vertices.row(mesh.faces(f, 0)).transpose(),
                                                          mesh.vertices.row(mesh.faces(f, 1)).transpose(),
                                                          mesh.vertices.row(mesh.faces(f, 2)).transpose());
      best = std::min(best, (q - p).norm());
    }
    const ClosestPoint c = query.query(p);
    ASSERT_NEAR(c.distance, best, 1e-6f);
    EXPECT_NEAR(c.barycentric.sum(), 1.0f, 1e-5f);
    EXPECT_GE(c.barycentric.minCoeff(), -1e-6f);
  }
}

TEST(ClosestPoint, TriangleRegions) {
  const Eigen::Vector3f a(0, 0, 0), b(1, 0, 0), c(0, 1, 0);
  Eigen::Vector3f w;
  EXPECT_TRUE(closest_point_on_triangle({0.2f, 0.2f, 1.0f}, a, b, c, &w).isApprox(Eigen::Vector3f(0.2f, 0.2f, 0)));
  EXPECT_TRUE(w.isApprox(Eigen::Vector3f(0.6f, 0.2f, 0.2f)));
  EXPECT_TRUE(closest_point_on_triangle({-1, -1, 0}, a, b, c).isApprox(a));
  EXPECT_TRUE(closest_point_on_triangle({2, -1, 0}, a, b, c).isApprox(b));
  EXPECT_TRUE(closest_point_on_triangle({1, 1, 0}, a, b, c).isApprox(Eigen::Vector3f(0.5f, 0.5f, 0)));
}

}  // namespace
}  // namespace atu::geometry
