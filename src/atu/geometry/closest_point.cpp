#include "atu/geometry/closest_point.h"

#include <limits>

namespace atu::geometry {

Eigen::Vector3f closest_point_on_triangle(const Eigen::Vector3f& p, const Eigen::Vector3f& a, const Eigen::Vector3f& b,
                                          const Eigen::Vector3f& c, Eigen::Vector3f* weights) {
  const auto done = [&](const Eigen::Vector3f& w) {
    if (weights) *weights = w;
    return Eigen::Vector3f(w[0] * a + w[1] * b + w[2] * c);
  };
  const Eigen::Vector3f ab = b - a, ac = c - a, ap = p - a;
  const float d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return done({1, 0, 0});
  const Eigen::Vector3f bp = p - b;
  const float d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return done({0, 1, 0});
  const float vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const float v = d1 / (d1 - d3);
    return done({1 - v, v, 0});
  }
  const Eigen::Vector3f cp = p - c;
  const float d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return done({0, 0, 1});
  const float vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const float w = d2 / (d2 - d6);
    return done({1 - w, 0, w});
  }
  const float va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const float w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return done({0, 1 - w, w});
  }
  const float denom = va + vb + vc;
  if (!(std::abs(denom) > 0)) return done({1, 0, 0});  // degenerate triangle
  const float v = vb / denom, w = vc / denom;
  return done({1 - v - w, v, w});
}

ClosestPointQuery::ClosestPointQuery(const MatX3f& vertices, const MatX3i& faces) : vertices_(vertices), faces_(faces) {
  MatX3f centroids(faces.rows(), 3);
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    const Eigen::RowVector3f c =
        (vertices.row(faces(f, 0)) + vertices.row(faces(f, 1)) + vertices.row(faces(f, 2))) / 3.0f;
    centroids.row(f) = c;
    for (int k = 0; k < 3; ++k) max_radius_ = std::max(max_radius_, (vertices.row(faces(f, k)) - c).norm());
  }
  centroids_ = std::make_unique<PointIndex>(std::move(centroids));
}

ClosestPoint ClosestPointQuery::query(const Eigen::Vector3f& p) const {
  ClosestPoint best;
  best.distance = std::numeric_limits<float>::max();
  const auto consider = [&](int f) {
    Eigen::Vector3f w;
    const Eigen::Vector3f q = closest_point_on_triangle(p, vertices_.row(faces_(f, 0)).transpose(),
                                                        vertices_.row(faces_(f, 1)).transpose(),
                                                        vertices_.row(faces_(f, 2)).transpose(), &w);
    const float d = (q - p).norm();
    if (d < best.distance) best = {f, q, w, d};
  };
  for (int f : centroids_->k_nearest(p, 8)) consider(f);
  // Any face with a closer point has its centroid within distance + max_radius.
  for (int f : centroids_->within(p, best.distance + max_radius_)) consider(f);
  return best;
}

}  // namespace atu::geometry
