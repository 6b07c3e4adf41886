// Nearest neighbours among 3D points: a k-d tree (Debian's nanoflann) over a point set.
#pragma once

#include <memory>
#include <vector>

#include "atu/core/matrix_types.h"

namespace atu::geometry {

class PointIndex {
 public:
  explicit PointIndex(MatX3f points);  // (N,3); copied, so the caller may change its own
  ~PointIndex();
  PointIndex(const PointIndex&) = delete;
  PointIndex& operator=(const PointIndex&) = delete;

  int size() const { return static_cast<int>(points_.rows()); }
  const MatX3f& points() const { return points_; }
  // Index of the nearest point (and its squared distance).
  int nearest(const Eigen::Vector3f& query, float* squared_distance = nullptr) const;
  // The k nearest (fewer when the set is smaller), closest first.
  std::vector<int> k_nearest(const Eigen::Vector3f& query, int k) const;
  // Every point within `radius`.
  std::vector<int> within(const Eigen::Vector3f& query, float radius) const;

 private:
  struct Tree;
  MatX3f points_;
  std::unique_ptr<Tree> tree_;
};

}  // namespace atu::geometry
