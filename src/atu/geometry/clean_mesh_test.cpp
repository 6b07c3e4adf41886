#include "atu/geometry/clean_mesh.h"

#include <gtest/gtest.h>

#include "atu/geometry/edge_topology.h"
#include "atu/geometry/orient_faces.h"
#include "atu/geometry/primitives.h"
#include "atu/geometry/remove_degenerate_faces.h"
#include "atu/geometry/weld_vertices.h"

namespace atu::geometry {
namespace {

// A box as importers deliver it: every face with its own three vertices (split along seams).
TriangleMesh split_box() {
  const TriangleMesh box = make_box(Eigen::Vector3f::Zero(), Eigen::Vector3f(1, 2, 3));
  TriangleMesh split;
  split.vertices.resize(box.num_faces() * 3, 3);
  split.faces.resize(box.num_faces(), 3);
  for (int f = 0; f < box.num_faces(); ++f) {
    for (int k = 0; k < 3; ++k) {
      split.vertices.row(f * 3 + k) = box.vertices.row(box.faces(f, k));
      split.faces(f, k) = f * 3 + k;
    }
  }
  return split;
}

double signed_volume(const TriangleMesh& m) {
  double v = 0;
  for (int f = 0; f < m.num_faces(); ++f) {
    const Eigen::Vector3d a = m.vertices.row(m.faces(f, 0)).cast<double>();
    const Eigen::Vector3d b = m.vertices.row(m.faces(f, 1)).cast<double>();
    const Eigen::Vector3d c = m.vertices.row(m.faces(f, 2)).cast<double>();
    v += a.dot(b.cross(c)) / 6.0;
  }
  return v;
}

TEST(WeldVertices, JoinsSeamSplitVertices) {
  const TriangleMesh split = split_box();
  ASSERT_FALSE(edge_topology(split.faces).watertight());
  const WeldResult welded = weld_vertices(split, 1e-5f);
  EXPECT_EQ(welded.mesh.num_vertices(), 8);
  EXPECT_EQ(welded.merged, 36 - 8);
  EXPECT_TRUE(edge_topology(welded.mesh.faces).watertight());
}

TEST(WeldVertices, KeepsVerticesFartherThanTolerance) {
  TriangleMesh m;
  m.vertices.resize(3, 3);
  m.vertices << 0, 0, 0, 0.001f, 0, 0, 0.0000001f, 0, 0;
  m.faces.resize(0, 3);
  EXPECT_EQ(weld_vertices(m, 1e-5f).mesh.num_vertices(), 2);
}

TEST(RemoveDegenerateFaces, DropsRepeatedZeroAreaAndDuplicates) {
  MatX3f v(4, 3);
  v << 0, 0, 0, 1, 0, 0, 0, 1, 0, 2, 0, 0;
  MatX3i f(5, 3);
  f << 0, 1, 2,  // good
      0, 0, 2,   // repeated index
      0, 1, 3,   // collinear: zero area
      2, 0, 1,   // duplicate of the first (rotated)
      1, 3, 2;   // good
  DegenerateFaceReport report;
  const MatX3i kept = remove_degenerate_faces(v, f, 1e-12f, &report);
  EXPECT_EQ(kept.rows(), 2);
  EXPECT_EQ(report.repeated_index, 1);
  EXPECT_EQ(report.zero_area, 1);
  EXPECT_EQ(report.duplicate, 1);
}

TEST(OrientFaces, MakesAClosedMeshConsistentAndOutward) {
  TriangleMesh sphere = make_uv_sphere(Eigen::Vector3f(3, 0, 0), 1.0f, 12, 16);
  const double volume = signed_volume(sphere);
  ASSERT_GT(volume, 0);
  for (int f = 0; f < sphere.num_faces(); f += 3) std::swap(sphere.faces(f, 1), sphere.faces(f, 2));
  EXPECT_FALSE(edge_topology(sphere.faces).consistently_oriented());
  orient_faces(sphere.vertices, sphere.faces);
  EXPECT_TRUE(edge_topology(sphere.faces).consistently_oriented());
  EXPECT_NEAR(signed_volume(sphere), volume, 1e-4);
}

TEST(OrientFaces, TurnsAnInsideOutMeshOutward) {
  TriangleMesh box = make_box(Eigen::Vector3f(0, 5, 0), Eigen::Vector3f::Ones());
  box.faces.col(1).swap(box.faces.col(2));
  ASSERT_LT(signed_volume(box), 0);
  const OrientReport report = orient_faces(box.vertices, box.faces);
  EXPECT_NEAR(signed_volume(box), 1.0, 1e-5);
  EXPECT_EQ(report.flipped_outward, 12);
}

TEST(CleanMesh, ImportLikeInputBecomesOneWatertightComponent) {
  CleanReport report;
  const TriangleMesh clean = clean_mesh(split_box(), {}, &report);
  EXPECT_EQ(clean.num_vertices(), 8);
  EXPECT_EQ(clean.num_faces(), 12);
  EXPECT_EQ(report.welded_vertices, 28);
  const EdgeTopology topo = edge_topology(clean.faces);
  EXPECT_TRUE(topo.watertight());
  EXPECT_TRUE(topo.consistently_oriented());
  EXPECT_EQ(connected_components(clean.faces, clean.num_vertices()), 1);
  EXPECT_NEAR(signed_volume(clean), 6.0, 1e-4);
}

TEST(EdgeTopology, CountsComponentsAndBoundaries) {
  TriangleMesh two = concatenate(make_box(Eigen::Vector3f::Zero(), Eigen::Vector3f::Ones()),
                                 make_uv_sphere(Eigen::Vector3f(4, 0, 0), 1, 6, 8));
  EXPECT_EQ(connected_components(two.faces, two.num_vertices()), 2);
  EXPECT_TRUE(edge_topology(two.faces).watertight());
  two.faces.conservativeResize(two.faces.rows() - 1, 3);  // open a hole
  const EdgeTopology open = edge_topology(two.faces);
  EXPECT_EQ(open.boundary_edges, 3);
  EXPECT_FALSE(open.watertight());
}

TEST(VertexAdjacency, BoxCornersHaveTheirEdgeNeighbours) {
  const TriangleMesh box = make_box(Eigen::Vector3f::Zero(), Eigen::Vector3f::Ones());
  const VertexAdjacency adj = vertex_adjacency(box.faces, box.num_vertices());
  int total = 0;
  for (int v = 0; v < 8; ++v) {
    const int degree = adj.offsets[v + 1] - adj.offsets[v];
    EXPECT_GE(degree, 3);
    total += degree;
  }
  EXPECT_EQ(total, 2 * 18);  // 12 box edges + 6 face diagonals, each counted twice
}

}  // namespace
}  // namespace atu::geometry
