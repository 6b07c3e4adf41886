// Undirected edges of a triangle mesh with the faces around each, from one sort of the
// half-edges. Answers watertightness, boundary and non-manifold counts and face adjacency.
#pragma once

#include <vector>

#include "atu/geometry/triangle_mesh.h"

namespace atu::geometry {

struct EdgeTopology {
  // Face across each edge of each face: neighbor(f, k) is the face sharing edge
  // (faces(f,k), faces(f,(k+1)%3)), or -1 on a boundary or non-manifold edge.
  MatX3i face_neighbor;
  int num_edges = 0;
  int boundary_edges = 0;      // used by one face
  int nonmanifold_edges = 0;   // used by three or more faces
  int inconsistent_edges = 0;  // two faces traversing it in the same direction

  bool watertight() const { return boundary_edges == 0 && nonmanifold_edges == 0; }
  bool consistently_oriented() const { return inconsistent_edges == 0; }
};

EdgeTopology edge_topology(const MatX3i& faces);

// Vertex-connected components: component id (0-based) per face, count returned.
int connected_components(const MatX3i& faces, int num_vertices, Eigen::VectorXi* face_component = nullptr);

// Vertex neighbours through edges (one-ring), CSR: neighbours of v are
// adjacency[offsets[v] .. offsets[v+1]).
struct VertexAdjacency {
  std::vector<int> offsets;
  std::vector<int> neighbors;
};
VertexAdjacency vertex_adjacency(const MatX3i& faces, int num_vertices);

}  // namespace atu::geometry
