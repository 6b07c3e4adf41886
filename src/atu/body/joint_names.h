// The two skeletons every loss in atu speaks: SMPL's 24 joints and MediaPipe BlazePose's 33
// landmarks. Each body model maps its own joints onto both (joint_map.h), so registration,
// tracking and the benchmark never depend on which model is used.
#pragma once

#include <array>
#include <string>

namespace atu::body {

constexpr int kSmplJointCount = 24;
constexpr int kBlazePoseLandmarkCount = 33;

// SMPL's joint order (kintree of the official model).
extern const std::array<const char*, kSmplJointCount> kSmplJointNames;
// SMPL's parent of each joint (-1 for the pelvis).
extern const std::array<int, kSmplJointCount> kSmplParents;
// BlazePose's landmark order (0 nose ... 32 right foot index).
extern const std::array<const char*, kBlazePoseLandmarkCount> kBlazePoseLandmarkNames;

int smpl_joint_index(const std::string& name);  // -1 if not an SMPL joint name

// Joints of the SMPL skeleton that are named with a side: the index of its mirror, or itself.
int smpl_mirror(int joint);

}  // namespace atu::body
