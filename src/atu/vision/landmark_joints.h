// From the 33 BlazePose landmarks to the 24 SMPL joint names, so detections speak the same
// skeleton as every body model's smpl_joints map: limbs map one to one (hips, knees,
// ankles, shoulders, elbows, wrists); the rest are averages and interpolations of landmarks
// (pelvis = mid-hip, neck = mid-shoulder, head = mid-ear, spine1..3 along pelvis -> neck,
// collars between neck and shoulders, feet = mean of heel and toe, hands = mean of index and
// pinky). Confidence of a joint: the smallest visibility among the landmarks it uses.
#pragma once

#include <array>

#include "atu/core/matrix_types.h"
#include "atu/vision/blazepose.h"

namespace atu::vision {

// (24,33) weights: joint_k = sum_l weights(k, l) landmark_l.
const Eigen::Matrix<double, 24, 33>& smpl_from_blazepose();

struct MappedJoints {
  std::array<Eigen::Vector3d, 24> position;  // same units as the input (pixels, or metres)
  std::array<double, 24> confidence;
};

// From 2D (z ignored) image landmarks...
MappedJoints smpl_joints_from_landmarks(const std::array<Landmark, 33>& landmarks);
// ...or from 3D points with one confidence each.
MappedJoints smpl_joints_from_points(const std::array<Eigen::Vector3d, 33>& points, const std::array<double, 33>& confidence);

}  // namespace atu::vision
