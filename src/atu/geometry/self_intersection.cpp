#include "atu/geometry/self_intersection.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <mutex>
#include <unordered_map>
#include <vector>

#include "atu/core/parallel.h"

namespace atu::geometry {
namespace {

// Segment p->q against triangle (a, b, c), strict interior crossing (Moller-Trumbore).
bool segment_crosses_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& q, const Eigen::Vector3d& a,
                              const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d dir = q - p, e1 = b - a, e2 = c - a;
  const Eigen::Vector3d h = dir.cross(e2);
  const double det = e1.dot(h);
  const double scale = e1.norm() * e2.norm() * dir.norm();
  if (std::abs(det) <= 1e-12 * scale) return false;  // parallel or degenerate
  const Eigen::Vector3d s = p - a;
  const double u = s.dot(h) / det;
  if (u <= 0 || u >= 1) return false;
  const Eigen::Vector3d k = s.cross(e1);
  const double v = dir.dot(k) / det;
  if (v <= 0 || u + v >= 1) return false;
  const double t = e2.dot(k) / det;
  return t > 0 && t < 1;
}

}  // namespace

int64_t count_self_intersections(const MatX3f& vertices, const MatX3i& faces, int64_t max_pairs,
                                 std::vector<std::pair<int, int>>* pairs) {
  std::mutex pairs_mutex;
  const Eigen::Index nf = faces.rows();
  if (nf == 0) return 0;
  // Cell size: about twice the mean face extent.
  double mean_extent = 0;
  std::vector<Eigen::AlignedBox3f> boxes(static_cast<size_t>(nf));
  for (Eigen::Index f = 0; f < nf; ++f) {
    for (int k = 0; k < 3; ++k) boxes[f].extend(vertices.row(faces(f, k)).transpose());
    mean_extent += boxes[f].sizes().maxCoeff();
  }
  const float cell = static_cast<float>(std::max(1e-9, 2 * mean_extent / nf));
  struct Cell {
    Eigen::Vector3i coords;
    std::vector<int> faces;
  };
  auto key = [](const Eigen::Vector3i& c) {
    return (static_cast<int64_t>(c.x()) * 73856093) ^ (static_cast<int64_t>(c.y()) * 19349663) ^
           (static_cast<int64_t>(c.z()) * 83492791);
  };
  std::unordered_map<int64_t, std::vector<Cell>> grid;  // hash -> cells (collisions kept apart)
  for (Eigen::Index f = 0; f < nf; ++f) {
    const Eigen::Vector3i lo = (boxes[f].min() / cell).array().floor().cast<int>();
    const Eigen::Vector3i hi = (boxes[f].max() / cell).array().floor().cast<int>();
    for (int x = lo.x(); x <= hi.x(); ++x)
      for (int y = lo.y(); y <= hi.y(); ++y)
        for (int z = lo.z(); z <= hi.z(); ++z) {
          const Eigen::Vector3i c(x, y, z);
          auto& bucket = grid[key(c)];
          auto it = std::find_if(bucket.begin(), bucket.end(), [&](const Cell& e) { return e.coords == c; });
          if (it == bucket.end()) {
            bucket.push_back({c, {}});
            it = bucket.end() - 1;
          }
          it->faces.push_back(static_cast<int>(f));
        }
  }
  std::vector<Cell> cells;
  for (auto& [k, bucket] : grid) {
    for (Cell& c : bucket) {
      if (c.faces.size() > 1) cells.push_back(std::move(c));
    }
  }
  std::atomic<int64_t> count{0};
  auto tri = [&](int f, int k) { return vertices.row(faces(f, k)).transpose().cast<double>().eval(); };
  parallel_for(0, static_cast<int64_t>(cells.size()), 16, [&](int64_t b, int64_t e) {
    for (int64_t c = b; c < e; ++c) {
      if (max_pairs > 0 && count.load() >= max_pairs) return;
      const std::vector<int>& list = cells[c].faces;
      for (size_t i = 0; i < list.size(); ++i) {
        for (size_t j = i + 1; j < list.size(); ++j) {
          const int fa = list[i], fb = list[j];
          // Count each pair once: in the cell holding the minimum corner of the boxes' overlap.
          const Eigen::AlignedBox3f overlap = boxes[fa].intersection(boxes[fb]);
          if (overlap.isEmpty()) continue;
          const Eigen::Vector3i owner = (overlap.min() / cell).array().floor().cast<int>();
          if (owner != cells[c].coords) continue;
          bool shares = false;
          for (int u = 0; u < 3; ++u)
            for (int v = 0; v < 3; ++v) shares = shares || faces(fa, u) == faces(fb, v);
          if (shares) continue;
          bool hit = false;
          for (int k = 0; k < 3 && !hit; ++k) {
            hit = segment_crosses_triangle(tri(fa, k), tri(fa, (k + 1) % 3), tri(fb, 0), tri(fb, 1), tri(fb, 2)) ||
                  segment_crosses_triangle(tri(fb, k), tri(fb, (k + 1) % 3), tri(fa, 0), tri(fa, 1), tri(fa, 2));
          }
          if (hit) {
            ++count;
            if (pairs) {
              std::lock_guard<std::mutex> lock(pairs_mutex);
              pairs->emplace_back(fa, fb);
            }
          }
        }
      }
    }
  });
  return count.load();
}

}  // namespace atu::geometry
