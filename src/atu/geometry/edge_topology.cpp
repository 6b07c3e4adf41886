#include "atu/geometry/edge_topology.h"

#include <algorithm>
#include <numeric>

namespace atu::geometry {
namespace {

struct HalfEdge {
  int lo, hi;  // vertex indices, lo < hi
  int face;
  int8_t slot;     // k: the edge is (faces(f,k), faces(f,k+1))
  bool forward;    // true when the face traverses lo -> hi
};

int find_root(std::vector<int>& parent, int v) {
  while (parent[v] != v) {
    parent[v] = parent[parent[v]];
    v = parent[v];
  }
  return v;
}

}  // namespace

EdgeTopology edge_topology(const MatX3i& faces) {
  const Eigen::Index nf = faces.rows();
  std::vector<HalfEdge> half(static_cast<size_t>(nf) * 3);
  for (Eigen::Index f = 0; f < nf; ++f) {
    for (int k = 0; k < 3; ++k) {
      const int a = faces(f, k), b = faces(f, (k + 1) % 3);
      half[static_cast<size_t>(f) * 3 + k] = {std::min(a, b), std::max(a, b), static_cast<int>(f),
                                              static_cast<int8_t>(k), a < b};
    }
  }
  std::sort(half.begin(), half.end(), [](const HalfEdge& x, const HalfEdge& y) {
    return x.lo != y.lo ? x.lo < y.lo : x.hi < y.hi;
  });

  EdgeTopology topo;
  topo.face_neighbor = MatX3i::Constant(nf, 3, -1);
  for (size_t i = 0; i < half.size();) {
    size_t j = i;
    while (j < half.size() && half[j].lo == half[i].lo && half[j].hi == half[i].hi) ++j;
    const size_t count = j - i;
    ++topo.num_edges;
    if (count == 1) {
      ++topo.boundary_edges;
    } else if (count == 2) {
      const HalfEdge& a = half[i];
      const HalfEdge& b = half[i + 1];
      topo.face_neighbor(a.face, a.slot) = b.face;
      topo.face_neighbor(b.face, b.slot) = a.face;
      if (a.forward == b.forward) ++topo.inconsistent_edges;
    } else {
      ++topo.nonmanifold_edges;
    }
    i = j;
  }
  return topo;
}

int connected_components(const MatX3i& faces, int num_vertices, Eigen::VectorXi* face_component) {
  std::vector<int> parent(static_cast<size_t>(num_vertices));
  std::iota(parent.begin(), parent.end(), 0);
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    const int r0 = find_root(parent, faces(f, 0));
    for (int k = 1; k < 3; ++k) {
      const int rk = find_root(parent, faces(f, k));
      if (rk != r0) parent[rk] = r0;
    }
  }
  std::vector<int> label(static_cast<size_t>(num_vertices), -1);
  int count = 0;
  if (face_component) face_component->resize(faces.rows());
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    const int root = find_root(parent, faces(f, 0));
    if (label[root] < 0) label[root] = count++;
    if (face_component) (*face_component)(f) = label[root];
  }
  return count;
}

VertexAdjacency vertex_adjacency(const MatX3i& faces, int num_vertices) {
  std::vector<std::pair<int, int>> pairs;
  pairs.reserve(static_cast<size_t>(faces.rows()) * 6);
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int a = faces(f, k), b = faces(f, (k + 1) % 3);
      pairs.emplace_back(a, b);
      pairs.emplace_back(b, a);
    }
  }
  std::sort(pairs.begin(), pairs.end());
  pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
  VertexAdjacency adj;
  adj.offsets.assign(static_cast<size_t>(num_vertices) + 1, 0);
  for (const auto& p : pairs) adj.offsets[static_cast<size_t>(p.first) + 1]++;
  for (int v = 0; v < num_vertices; ++v) adj.offsets[v + 1] += adj.offsets[v];
  adj.neighbors.resize(pairs.size());
  for (size_t i = 0; i < pairs.size(); ++i) adj.neighbors[i] = pairs[i].second;
  return adj;
}

}  // namespace atu::geometry
