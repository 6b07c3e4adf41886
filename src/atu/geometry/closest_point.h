// Exact closest points on a triangle mesh (not the nearest vertex): candidate faces come from a
// k-d tree over face centroids, widened by the largest centroid-to-corner distance so no
// closer face can be missed; each candidate is solved exactly (Ericson, Real-Time Collision
// Detection, 5.1.5).
#pragma once

#include <memory>

#include "atu/core/matrix_types.h"
#include "atu/geometry/point_index.h"

namespace atu::geometry {

// Closest point to p on triangle (a, b, c); barycentrics (of a, b, c) returned in weights.
Eigen::Vector3f closest_point_on_triangle(const Eigen::Vector3f& p, const Eigen::Vector3f& a, const Eigen::Vector3f& b,
                                          const Eigen::Vector3f& c, Eigen::Vector3f* weights = nullptr);

struct ClosestPoint {
  int face = -1;
  Eigen::Vector3f point = Eigen::Vector3f::Zero();
  Eigen::Vector3f barycentric = Eigen::Vector3f::Zero();  // in [0,1], sums to 1
  float distance = 0;
};

class ClosestPointQuery {
 public:
  ClosestPointQuery(const MatX3f& vertices, const MatX3i& faces);  // both copied
  ClosestPoint query(const Eigen::Vector3f& p) const;

 private:
  MatX3f vertices_;
  MatX3i faces_;
  std::unique_ptr<PointIndex> centroids_;
  float max_radius_ = 0;
};

}  // namespace atu::geometry
