#include "atu/body/joint_names.h"

#include <cstring>

namespace atu::body {

const std::array<const char*, kSmplJointCount> kSmplJointNames = {
    "pelvis",         "left_hip",       "right_hip",  "spine1",      "left_knee",   "right_knee",
    "spine2",         "left_ankle",     "right_ankle", "spine3",      "left_foot",   "right_foot",
    "neck",           "left_collar",    "right_collar", "head",       "left_shoulder", "right_shoulder",
    "left_elbow",     "right_elbow",    "left_wrist", "right_wrist", "left_hand",   "right_hand"};

const std::array<int, kSmplJointCount> kSmplParents = {-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8,
                                                       9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21};

const std::array<const char*, kBlazePoseLandmarkCount> kBlazePoseLandmarkNames = {
    "nose",           "left_eye_inner",  "left_eye",        "left_eye_outer", "right_eye_inner",
    "right_eye",      "right_eye_outer", "left_ear",        "right_ear",      "mouth_left",
    "mouth_right",    "left_shoulder",   "right_shoulder",  "left_elbow",     "right_elbow",
    "left_wrist",     "right_wrist",     "left_pinky",      "right_pinky",    "left_index",
    "right_index",    "left_thumb",      "right_thumb",     "left_hip",       "right_hip",
    "left_knee",      "right_knee",      "left_ankle",      "right_ankle",    "left_heel",
    "right_heel",     "left_foot_index", "right_foot_index"};

int smpl_joint_index(const std::string& name) {
  for (int j = 0; j < kSmplJointCount; ++j) {
    if (name == kSmplJointNames[j]) return j;
  }
  return -1;
}

int smpl_mirror(int joint) {
  const std::string name = kSmplJointNames[joint];
  if (name.rfind("left_", 0) == 0) return smpl_joint_index("right_" + name.substr(5));
  if (name.rfind("right_", 0) == 0) return smpl_joint_index("left_" + name.substr(6));
  return joint;
}

}  // namespace atu::body
