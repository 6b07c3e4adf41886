#include "atu/vision/landmark_joints.h"

#include <algorithm>

namespace atu::vision {

const Eigen::Matrix<double, 24, 33>& smpl_from_blazepose() {
  static const Eigen::Matrix<double, 24, 33> w = [] {
    Eigen::Matrix<double, 24, 33> m = Eigen::Matrix<double, 24, 33>::Zero();
    auto set = [&](int joint, std::initializer_list<std::pair<int, double>> terms) {
      for (const auto& [landmark, weight] : terms) m(joint, landmark) += weight;
    };
    // pelvis, hips, knees, ankles
    set(0, {{23, 0.5}, {24, 0.5}});
    set(1, {{23, 1.0}});
    set(2, {{24, 1.0}});
    set(4, {{25, 1.0}});
    set(5, {{26, 1.0}});
    set(7, {{27, 1.0}});
    set(8, {{28, 1.0}});
    // spine1..3 at 1/4, 1/2, 2/3 from the pelvis to the neck (mid-shoulder)
    for (const auto& [joint, t] : {std::pair{3, 0.25}, std::pair{6, 0.5}, std::pair{9, 0.67}}) {
      set(joint, {{23, 0.5 * (1 - t)}, {24, 0.5 * (1 - t)}, {11, 0.5 * t}, {12, 0.5 * t}});
    }
    // feet: between heel and toe
    set(10, {{29, 0.5}, {31, 0.5}});
    set(11, {{30, 0.5}, {32, 0.5}});
    set(12, {{11, 0.5}, {12, 0.5}});  // neck
    set(13, {{11, 0.75}, {12, 0.25}});  // collars: between neck and shoulder
    set(14, {{12, 0.75}, {11, 0.25}});
    set(15, {{7, 0.5}, {8, 0.5}});  // head: between the ears
    set(16, {{11, 1.0}});
    set(17, {{12, 1.0}});
    set(18, {{13, 1.0}});
    set(19, {{14, 1.0}});
    set(20, {{15, 1.0}});
    set(21, {{16, 1.0}});
    set(22, {{19, 0.5}, {17, 0.5}});  // hands: between index and pinky
    set(23, {{20, 0.5}, {18, 0.5}});
    return m;
  }();
  return w;
}

MappedJoints smpl_joints_from_points(const std::array<Eigen::Vector3d, 33>& points, const std::array<double, 33>& confidence) {
  const auto& w = smpl_from_blazepose();
  MappedJoints out;
  for (int k = 0; k < 24; ++k) {
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    double c = 1.0;
    for (int l = 0; l < 33; ++l) {
      if (w(k, l) == 0) continue;
      p += w(k, l) * points[l];
      c = std::min(c, confidence[l]);
    }
    out.position[k] = p;
    out.confidence[k] = c;
  }
  return out;
}

MappedJoints smpl_joints_from_landmarks(const std::array<Landmark, 33>& landmarks) {
  std::array<Eigen::Vector3d, 33> points;
  std::array<double, 33> confidence;
  for (int l = 0; l < 33; ++l) {
    points[l] = {landmarks[l].x, landmarks[l].y, landmarks[l].z};
    confidence[l] = landmarks[l].visibility;
  }
  return smpl_joints_from_points(points, confidence);
}

}  // namespace atu::vision
