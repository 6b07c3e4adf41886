#include "atu/geometry/surface_nets.h"

#include <gtest/gtest.h>

#include "atu/geometry/edge_topology.h"

namespace atu::geometry {
namespace {

TEST(SurfaceNets, SphereBecomesAClosedOutwardMeshOnTheSurface) {
  Grid3 grid;
  grid.cell = 0.05f;
  grid.origin = Eigen::Vector3f::Constant(-1.2f);
  grid.nx = grid.ny = grid.nz = 49;
  const TriangleMesh m = surface_nets([](const Eigen::Vector3f& p) { return p.norm() - 1.0f; }, grid);
  ASSERT_GT(m.num_faces(), 1000);
  const EdgeTopology topo = edge_topology(m.faces);
  EXPECT_TRUE(topo.watertight());
  EXPECT_TRUE(topo.consistently_oriented());
  EXPECT_EQ(connected_components(m.faces, m.num_vertices()), 1);
  double volume = 0;
  for (int f = 0; f < m.num_faces(); ++f) {
    const Eigen::Vector3d a = m.vertices.row(m.faces(f, 0)).cast<double>(), b = m.vertices.row(m.faces(f, 1)).cast<double>(),
                          c = m.vertices.row(m.faces(f, 2)).cast<double>();
    volume += a.dot(b.cross(c)) / 6;
  }
  EXPECT_NEAR(volume, 4.0 / 3.0 * M_PI, 0.1);
  for (int v = 0; v < m.num_vertices(); ++v) EXPECT_NEAR(m.vertices.row(v).norm(), 1.0f, 0.03f);
}

TEST(SurfaceNets, TwoBlobsGiveTwoComponents) {
  Grid3 grid;
  grid.cell = 0.1f;
  grid.origin = Eigen::Vector3f(-2, -1, -1);
  grid.nx = 41;
  grid.ny = grid.nz = 21;
  const TriangleMesh m = surface_nets(
      [](const Eigen::Vector3f& p) {
        return std::min((p - Eigen::Vector3f(-1, 0, 0)).norm() - 0.6f, (p - Eigen::Vector3f(1, 0, 0)).norm() - 0.6f);
      },
      grid);
  EXPECT_EQ(connected_components(m.faces, m.num_vertices()), 2);
}

}  // namespace
}  // namespace atu::geometry
