#include "atu/geometry/subdivide.h"

#include <algorithm>
#include <map>
#include <vector>

namespace atu::geometry {

TriangleMesh subdivide_midpoint(const TriangleMesh& m) {
  std::vector<Eigen::RowVector3f> v(static_cast<size_t>(m.vertices.rows()));
  for (Eigen::Index i = 0; i < m.vertices.rows(); ++i) v[i] = m.vertices.row(i);
  std::map<std::pair<int, int>, int> mid;
  const auto midpoint = [&](int a, int b) {
    const auto key = std::minmax(a, b);
    const auto it = mid.find(key);
    if (it != mid.end()) return it->second;
    v.push_back(0.5f * (v[a] + v[b]));
    return mid[key] = static_cast<int>(v.size()) - 1;
  };
  TriangleMesh out;
  out.faces.resize(m.faces.rows() * 4, 3);
  for (Eigen::Index i = 0; i < m.faces.rows(); ++i) {
    const int a = m.faces(i, 0), b = m.faces(i, 1), c = m.faces(i, 2);
    const int ab = midpoint(a, b), bc = midpoint(b, c), ca = midpoint(c, a);
    out.faces.row(4 * i) << a, ab, ca;
    out.faces.row(4 * i + 1) << ab, b, bc;
    out.faces.row(4 * i + 2) << ca, bc, c;
    out.faces.row(4 * i + 3) << ab, bc, ca;
  }
  out.vertices.resize(static_cast<Eigen::Index>(v.size()), 3);
  for (size_t i = 0; i < v.size(); ++i) out.vertices.row(static_cast<Eigen::Index>(i)) = v[i];
  return out;
}

}  // namespace atu::geometry
