#include "atu/geometry/split_nonmanifold.h"

#include <gtest/gtest.h>

#include "atu/geometry/edge_topology.h"
#include "atu/geometry/primitives.h"

namespace atu::geometry {
namespace {

TEST(SplitNonmanifold, TwoTetrahedraSharingAnEdgeBecomeTwoClosedSurfaces) {
  // Two tetrahedra glued along the edge (0,1): that edge has four faces.
  MatX3f v(6, 3);
  v << 0, 0, 0, 1, 0, 0, 0.5f, 1, 0.2f, 0.5f, 0.3f, 1, 0.5f, -1, 0.2f, 0.5f, -0.3f, -1;
  MatX3i f(8, 3);
  f << 0, 2, 1, 0, 1, 3, 1, 2, 3, 0, 3, 2,  // first
      0, 1, 4, 0, 5, 1, 1, 5, 4, 0, 4, 5;   // second
  ASSERT_EQ(edge_topology(f).nonmanifold_edges, 1);
  SplitReport report;
  const TriangleMesh out = split_nonmanifold({v, f}, &report);
  EXPECT_EQ(report.cut_edges, 1);
  EXPECT_EQ(report.added_vertices, 2);
  EXPECT_EQ(out.num_vertices(), 8);
  const EdgeTopology topo = edge_topology(out.faces);
  EXPECT_TRUE(topo.watertight());
  EXPECT_EQ(connected_components(out.faces, out.num_vertices()), 2);
}

TEST(SplitNonmanifold, ManifoldMeshIsUnchanged) {
  const TriangleMesh s = make_uv_sphere({0, 0, 0}, 1, 8, 10);
  SplitReport report;
  const TriangleMesh out = split_nonmanifold(s, &report);
  EXPECT_EQ(report.cut_edges, 0);
  EXPECT_EQ(out.num_vertices(), s.num_vertices());
  EXPECT_TRUE(edge_topology(out.faces).watertight());
}

}  // namespace
}  // namespace atu::geometry
