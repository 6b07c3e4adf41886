#include "atu/vision/mirror_average.h"

namespace atu::vision {
namespace {

Eigen::Vector2d image_point(const Landmark& l) { return {l.x, l.y}; }

}  // namespace

bool halves_agree(const PoseResult& plain, const PoseResult& other, BodyHalf half) {
  const auto [left, right] = torso_line(half);
  const Eigen::Vector2d u = image_point(plain.landmarks[left]) - image_point(plain.landmarks[right]);
  const Eigen::Vector2d v = image_point(other.landmarks[left]) - image_point(other.landmarks[right]);
  const double length2 = u.squaredNorm();
  return length2 > 1e-12 && u.dot(v) >= 0.5 * length2;
}

std::array<bool, 2> average_mirrored_reading(PoseResult& plain, const PoseResult& mirrored, double min_tracking) {
  const std::array<bool, 2> agree = {halves_agree(plain, mirrored, BodyHalf::kUpper),
                                     halves_agree(plain, mirrored, BodyHalf::kLower)};
  for (int k = 0; k < 33; ++k) {
    if (!agree[k >= kFirstLowerLandmark]) continue;
    Landmark& a = plain.landmarks[k];
    const Landmark& b = mirrored.landmarks[k];
    a.x = 0.5 * (a.x + b.x);
    a.y = 0.5 * (a.y + b.y);
    a.z = 0.5 * (a.z + b.z);
    a.visibility = 0.5 * (a.visibility + b.visibility);
    a.presence = 0.5 * (a.presence + b.presence);
    plain.world[k] = 0.5 * (plain.world[k] + mirrored.world[k]);
  }
  if (agree[0] && agree[1]) {
    for (int k = 0; k < 2; ++k) plain.roi_points[k] = 0.5 * (plain.roi_points[k] + mirrored.roi_points[k]);
    plain.next_roi = BlazePose::roi_from_points(plain.roi_points[0], plain.roi_points[1]);
    plain.pose_flag = 0.5 * (plain.pose_flag + mirrored.pose_flag);
    plain.found = plain.pose_flag >= min_tracking;
  }
  return agree;
}

}  // namespace atu::vision
