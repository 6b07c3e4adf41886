// Building a model's maps onto the SMPL joints and the BlazePose landmarks.
#pragma once

#include <array>
#include <string>

#include "atu/body/body_model_data.h"
#include "atu/body/joint_names.h"

namespace atu::body {

// SMPL joint k -> the model joint named model_joint[k] ("" or unknown: not mapped).
PointMap smpl_joint_map(const BodyModelData& model, const std::array<std::string, kSmplJointCount>& model_joint);

// By name: SMPL's own names, with the SMPL+H / SMPL-X hand joints standing in for
// left_hand / right_hand (the middle finger's base).
PointMap smpl_joint_map_by_name(const BodyModelData& model);

// The 33 BlazePose landmarks from the model's SMPL joints (shoulders, elbows, wrists, hips,
// knees, ankles) and from surface vertices found on the template (nose, eyes, ears, mouth,
// finger tips, heels, toes), assuming +Y up and the model facing +Z in its rest pose.
// Needs model.smpl_joints. Every landmark is valid when the model has the SMPL joints.
PointMap derive_blazepose_map(const BodyModelData& model);

// The model joint that SMPL joint `smpl_index` is (a one-hot row of model.smpl_joints), or -1.
int model_joint_of_smpl(const BodyModelData& model, int smpl_index);
// Rest-pose positions (K,3) of a map's points.
MatX3f rest_points(const BodyModelData& model, const PointMap& map);

}  // namespace atu::body
