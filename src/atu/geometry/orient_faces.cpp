#include "atu/geometry/orient_faces.h"

#include <deque>
#include <vector>

#include "atu/geometry/edge_topology.h"

namespace atu::geometry {
namespace {

// True when face g traverses the edge (a -> b) in the same direction (inconsistent with a face
// that also traverses a -> b).
bool traverses(const MatX3i& faces, int g, int a, int b) {
  for (int k = 0; k < 3; ++k) {
    if (faces(g, k) == a && faces(g, (k + 1) % 3) == b) return true;
  }
  return false;
}

}  // namespace

OrientReport orient_faces(const MatX3f& vertices, MatX3i& faces) {
  OrientReport report;
  const Eigen::Index nf = faces.rows();
  const EdgeTopology topo = edge_topology(faces);
  const MatX3i original = faces;
  std::vector<int> patch(static_cast<size_t>(nf), -1);
  std::vector<char> flipped(static_cast<size_t>(nf), 0);
  std::vector<char> closed;
  std::vector<std::vector<int>> members;
  std::deque<int> queue;

  for (Eigen::Index seed = 0; seed < nf; ++seed) {
    if (patch[seed] >= 0) continue;
    const int id = static_cast<int>(members.size());
    members.emplace_back();
    closed.push_back(1);
    patch[seed] = id;
    queue.push_back(static_cast<int>(seed));
    while (!queue.empty()) {
      const int f = queue.front();
      queue.pop_front();
      members[id].push_back(f);
      for (int k = 0; k < 3; ++k) {
        const int g = topo.face_neighbor(f, k);
        if (g < 0) closed[id] = 0;
        if (g < 0 || patch[g] >= 0) continue;
        // Slot k names an edge of f's original order; f's current traversal of it is reversed
        // when f was flipped.
        int a = original(f, k), b = original(f, (k + 1) % 3);
        if (flipped[f]) std::swap(a, b);
        if (traverses(faces, g, a, b)) {
          std::swap(faces(g, 1), faces(g, 2));
          flipped[g] = 1;
          ++report.flipped_for_consistency;
        } else {
          flipped[g] = 0;
        }
        patch[g] = id;
        queue.push_back(g);
      }
    }
  }
  report.patches = static_cast<int>(members.size());

  // Outward. A closed patch: positive signed volume about its centroid. An open patch (a
  // sheet, a garment) has no inside, so it keeps the orientation most of its area had.
  const Eigen::VectorXf areas = face_areas(vertices, faces);
  for (size_t id = 0; id < members.size(); ++id) {
    const auto& faces_in_patch = members[id];
    if (!closed[id]) {
      double kept_area = 0.0, flipped_area = 0.0;
      for (int f : faces_in_patch) (flipped[f] ? flipped_area : kept_area) += areas(f);
      if (flipped_area > kept_area) {
        for (int f : faces_in_patch) std::swap(faces(f, 1), faces(f, 2));
        report.flipped_outward += static_cast<int>(faces_in_patch.size());
      }
      continue;
    }
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (int f : faces_in_patch) {
      for (int k = 0; k < 3; ++k) centroid += vertices.row(faces(f, k)).transpose().cast<double>();
    }
    centroid /= 3.0 * static_cast<double>(faces_in_patch.size());
    double volume = 0.0;
    for (int f : faces_in_patch) {
      const Eigen::Vector3d a = vertices.row(faces(f, 0)).transpose().cast<double>() - centroid;
      const Eigen::Vector3d b = vertices.row(faces(f, 1)).transpose().cast<double>() - centroid;
      const Eigen::Vector3d c = vertices.row(faces(f, 2)).transpose().cast<double>() - centroid;
      volume += a.dot(b.cross(c));
    }
    if (volume < 0) {
      for (int f : faces_in_patch) std::swap(faces(f, 1), faces(f, 2));
      report.flipped_outward += static_cast<int>(faces_in_patch.size());
    }
  }
  return report;
}

}  // namespace atu::geometry
