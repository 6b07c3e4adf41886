#include "atu/geometry/remove_degenerate_faces.h"

#include <algorithm>
#include <array>
#include <unordered_set>
#include <vector>

namespace atu::geometry {
namespace {

struct TripleHash {
  size_t operator()(const std::array<int, 3>& t) const {
    return static_cast<size_t>(t[0]) * 2654435761u ^ static_cast<size_t>(t[1]) * 40503u ^
           static_cast<size_t>(t[2]);
  }
};

}  // namespace

MatX3i remove_degenerate_faces(const MatX3f& vertices, const MatX3i& faces, float min_area,
                               DegenerateFaceReport* report) {
  DegenerateFaceReport local;
  std::vector<Eigen::Index> kept;
  kept.reserve(static_cast<size_t>(faces.rows()));
  std::unordered_set<std::array<int, 3>, TripleHash> seen;
  seen.reserve(static_cast<size_t>(faces.rows()));
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    const int a = faces(f, 0), b = faces(f, 1), c = faces(f, 2);
    if (a == b || b == c || a == c) {
      ++local.repeated_index;
      continue;
    }
    const Eigen::Vector3f pa = vertices.row(a), pb = vertices.row(b), pc = vertices.row(c);
    if (0.5f * (pb - pa).cross(pc - pa).norm() <= min_area) {
      ++local.zero_area;
      continue;
    }
    std::array<int, 3> key{a, b, c};
    std::sort(key.begin(), key.end());
    if (!seen.insert(key).second) {
      ++local.duplicate;
      continue;
    }
    kept.push_back(f);
  }
  MatX3i out(static_cast<Eigen::Index>(kept.size()), 3);
  for (size_t i = 0; i < kept.size(); ++i) out.row(static_cast<Eigen::Index>(i)) = faces.row(kept[i]);
  if (report) *report = local;
  return out;
}

TriangleMesh remove_unreferenced_vertices(const TriangleMesh& mesh, Eigen::VectorXi* new_from_old) {
  Eigen::VectorXi map = Eigen::VectorXi::Constant(mesh.vertices.rows(), -1);
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
    for (int k = 0; k < 3; ++k) map(mesh.faces(f, k)) = 0;
  }
  int next = 0;
  for (Eigen::Index v = 0; v < map.size(); ++v) {
    if (map(v) == 0) map(v) = next++;
  }
  TriangleMesh out;
  out.vertices.resize(next, 3);
  for (Eigen::Index v = 0; v < map.size(); ++v) {
    if (map(v) >= 0) out.vertices.row(map(v)) = mesh.vertices.row(v);
  }
  out.faces.resize(mesh.faces.rows(), 3);
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
    for (int k = 0; k < 3; ++k) out.faces(f, k) = map(mesh.faces(f, k));
  }
  if (new_from_old) *new_from_old = std::move(map);
  return out;
}

}  // namespace atu::geometry
