#include "atu/geometry/weld_vertices.h"

#include <cmath>
#include <unordered_map>
#include <vector>

namespace atu::geometry {
namespace {

struct CellKey {
  int64_t x, y, z;
  bool operator==(const CellKey& o) const { return x == o.x && y == o.y && z == o.z; }
};
struct CellHash {
  size_t operator()(const CellKey& k) const {
    return static_cast<size_t>(k.x * 73856093LL ^ k.y * 19349663LL ^ k.z * 83492791LL);
  }
};

}  // namespace

WeldResult weld_vertices(const TriangleMesh& mesh, float tolerance) {
  const Eigen::Index n = mesh.vertices.rows();
  WeldResult result;
  result.new_from_old.resize(n);
  if (tolerance <= 0) tolerance = 1e-12f;
  const double cell = static_cast<double>(tolerance);
  const float tol2 = tolerance * tolerance;

  std::unordered_map<CellKey, std::vector<int>, CellHash> grid;
  grid.reserve(static_cast<size_t>(n));
  std::vector<int> kept_old;  // old index of each kept vertex
  kept_old.reserve(static_cast<size_t>(n));

  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Vector3f p = mesh.vertices.row(i);
    const CellKey key{static_cast<int64_t>(std::floor(p.x() / cell)),
                      static_cast<int64_t>(std::floor(p.y() / cell)),
                      static_cast<int64_t>(std::floor(p.z() / cell))};
    int found = -1;
    for (int dx = -1; dx <= 1 && found < 0; ++dx) {
      for (int dy = -1; dy <= 1 && found < 0; ++dy) {
        for (int dz = -1; dz <= 1 && found < 0; ++dz) {
          auto it = grid.find({key.x + dx, key.y + dy, key.z + dz});
          if (it == grid.end()) continue;
          for (int kept : it->second) {
            if ((mesh.vertices.row(kept_old[kept]).transpose() - p).squaredNorm() <= tol2) {
              found = kept;
              break;
            }
          }
        }
      }
    }
    if (found < 0) {
      found = static_cast<int>(kept_old.size());
      kept_old.push_back(static_cast<int>(i));
      grid[key].push_back(found);
    }
    result.new_from_old(i) = found;
  }

  result.mesh.vertices.resize(static_cast<Eigen::Index>(kept_old.size()), 3);
  for (size_t k = 0; k < kept_old.size(); ++k) result.mesh.vertices.row(k) = mesh.vertices.row(kept_old[k]);
  result.mesh.faces.resize(mesh.faces.rows(), 3);
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
    for (int k = 0; k < 3; ++k) result.mesh.faces(f, k) = result.new_from_old(mesh.faces(f, k));
  }
  result.merged = static_cast<int>(n - static_cast<Eigen::Index>(kept_old.size()));
  return result;
}

}  // namespace atu::geometry
