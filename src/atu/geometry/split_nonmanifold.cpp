#include "atu/geometry/split_nonmanifold.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <vector>

namespace atu::geometry {
namespace {

int find_root(std::vector<int>& parent, int x) {
  while (parent[x] != x) {
    parent[x] = parent[parent[x]];
    x = parent[x];
  }
  return x;
}

}  // namespace

TriangleMesh split_nonmanifold(const TriangleMesh& mesh, SplitReport* report) {
  SplitReport local;
  const Eigen::Index nf = mesh.faces.rows();
  // Faces of each undirected edge.
  std::map<std::pair<int, int>, std::vector<int>> edge_faces;
  for (Eigen::Index f = 0; f < nf; ++f) {
    for (int k = 0; k < 3; ++k) {
      const int a = mesh.faces(f, k), b = mesh.faces(f, (k + 1) % 3);
      edge_faces[{std::min(a, b), std::max(a, b)}].push_back(static_cast<int>(f));
    }
  }
  // Corners (face, slot) around each vertex, joined when their faces share a manifold edge
  // at that vertex; every class of corners becomes one vertex.
  std::vector<int> parent(static_cast<size_t>(nf) * 3);
  std::iota(parent.begin(), parent.end(), 0);
  auto corner_of = [&](int f, int v) {
    for (int k = 0; k < 3; ++k) {
      if (mesh.faces(f, k) == v) return f * 3 + k;
    }
    return -1;
  };
  auto join = [&](int f0, int f1, const std::pair<int, int>& edge) {
    for (int v : {edge.first, edge.second}) {
      const int a = find_root(parent, corner_of(f0, v)), b = find_root(parent, corner_of(f1, v));
      if (a != b) parent[a] = b;
    }
  };
  // Whether face f traverses the edge from its first to its second vertex.
  auto forward = [&](int f, const std::pair<int, int>& edge) {
    for (int k = 0; k < 3; ++k) {
      if (mesh.faces(f, k) == edge.first && mesh.faces(f, (k + 1) % 3) == edge.second) return true;
    }
    return false;
  };
  for (const auto& [edge, faces] : edge_faces) {
    if (faces.size() == 2) {
      join(faces[0], faces[1], edge);
      continue;
    }
    if (faces.size() < 2) continue;
    ++local.cut_edges;
    if (faces.size() % 2 != 0) continue;  // no consistent pairing: leave the edge cut
    // Sheets meeting at an edge: order the faces by the angle of their third vertex around
    // the edge and pair neighbours that traverse it in opposite directions.
    const Eigen::Vector3f a = mesh.vertices.row(edge.first), b = mesh.vertices.row(edge.second);
    const Eigen::Vector3f axis = (b - a).normalized();
    Eigen::Vector3f u = axis.unitOrthogonal(), w = axis.cross(u);
    std::vector<std::pair<float, int>> around;
    for (int f : faces) {
      int third = -1;
      for (int k = 0; k < 3; ++k) {
        if (mesh.faces(f, k) != edge.first && mesh.faces(f, k) != edge.second) third = mesh.faces(f, k);
      }
      const Eigen::Vector3f d = mesh.vertices.row(third).transpose() - a;
      around.emplace_back(std::atan2(d.dot(w), d.dot(u)), f);
    }
    std::sort(around.begin(), around.end());
    const size_t n = around.size();
    const size_t start = forward(around[0].second, edge) != forward(around[1].second, edge) ? 0 : 1;
    for (size_t i = 0; i < n; i += 2) join(around[(start + i) % n].second, around[(start + i + 1) % n].second, edge);
  }
  TriangleMesh out;
  out.faces.resize(nf, 3);
  std::map<int, int> new_vertex;  // corner class root -> vertex
  std::vector<Eigen::RowVector3f> positions;
  std::vector<int> uses(static_cast<size_t>(mesh.vertices.rows()), 0);
  for (Eigen::Index f = 0; f < nf; ++f) {
    for (int k = 0; k < 3; ++k) {
      const int root = find_root(parent, static_cast<int>(f * 3 + k));
      auto it = new_vertex.find(root);
      if (it == new_vertex.end()) {
        it = new_vertex.emplace(root, static_cast<int>(positions.size())).first;
        positions.push_back(mesh.vertices.row(mesh.faces(f, k)));
        ++uses[mesh.faces(f, k)];
      }
      out.faces(f, k) = it->second;
    }
  }
  out.vertices.resize(static_cast<Eigen::Index>(positions.size()), 3);
  for (size_t i = 0; i < positions.size(); ++i) out.vertices.row(static_cast<Eigen::Index>(i)) = positions[i];
  for (int u : uses) local.added_vertices += std::max(0, u - 1);
  if (report) *report = local;
  return out;
}

}  // namespace atu::geometry
