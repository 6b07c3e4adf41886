// Anatomical pose regularisers that need no training data: the extreme-bending prior of
// SMPLify (Bogo et al. 2016), which the paper adds to tracking (L_ex.ben. = sum over elbows
// and knees of exp(theta_i), theta_i the bend against the joint's natural direction), and
// per-joint rotation-angle limits.
//
// The bending term departs from SMPLify's form in one way: it is zero for a hinge bent the
// natural way. SMPLify's exp(-flexion) has a gradient everywhere, so on every frame it pulled
// each elbow and knee towards more flexion; on atu's tracking benchmark the track was better
// without the term than with it (README, "The bending term without its pull"). Here a hinge
// bent backwards by x costs exp(x) - 1 - x: smooth at x = 0 (it starts as x^2/2) and growing
// as SMPLify's does.
//
// Model-independent: each hinge's flexion axis comes from the model's rest skeleton (the
// forearm bends forward, +Z; the shin backwards, -Z), so it works for SMPL, MakeHuman and the
// default body alike.
#pragma once

#include <array>
#include <vector>

#include <torch/torch.h>

#include "atu/body/body_model_data.h"

namespace atu::body {

struct PoseLimits {
  std::vector<int> hinge_joints;  // model joints: left/right elbow, left/right knee (those present)
  torch::Tensor hinge_axes;       // (H,3) float32, unit: positive rotation about it flexes the joint
  torch::Tensor max_angle;        // (J) float32 radians, the largest plausible rotation of each joint
};

PoseLimits make_pose_limits(const BodyModelData& model);

// Flexion of each hinge (B,H) in radians (negative: bent backwards), pose (B,J,3) axis-angle.
torch::Tensor hinge_flexion(const PoseLimits& limits, const torch::Tensor& pose);
// sum_i exp(x_i) - 1 - x_i with x_i = max(0, -flexion_i): zero at the rest pose and for every
// natural bend, growing fast when a hinge bends the wrong way. (B). Differentiable, with a
// continuous gradient.
torch::Tensor extreme_bending_loss(const PoseLimits& limits, const torch::Tensor& pose);
// sum_j max(0, |theta_j| - max_angle_j)^2: (B). Differentiable (away from |theta| = 0).
torch::Tensor joint_limit_loss(const PoseLimits& limits, const torch::Tensor& pose);

// The torso's twist (B) in radians: the signed angle about the spine (pelvis -> neck) from the
// hip line (right hip -> left hip) to the shoulder line (right -> left shoulder), both
// projected onto the plane across the spine; about 0 at a rest pose. smpl_joints (B,24,3) in
// any frame (the angle does not depend on it). Per-joint limits do not bound it: the twist
// adds up over every joint between the pelvis and the shoulders (and the legs), and a
// skeleton may have joints SMPL lacks (MakeHuman's hip bones), so a body can face the camera
// with its legs and away from it with its chest.
torch::Tensor torso_twist(const torch::Tensor& smpl_joints);
// The SMPL joints torso_twist reads, in this order: pelvis, left and right hip, neck, left and
// right shoulder (for checking that a model defines them).
inline constexpr std::array<int, 6> kTorsoTwistSmplJoints = {0, 1, 2, 12, 16, 17};
// The same angle on BlazePose's 33 points (B,33,3), in any frame: the spine from the hips'
// midpoint to the shoulders' midpoint, the hip line from point 24 to 23, the shoulder line
// from 12 to 11. Within a few degrees of torso_twist on a body's own BlazePose points (the
// joints sit inside the body, the landmarks on it), so a body is compared with BlazePose's 3D
// landmarks on these.
torch::Tensor blazepose_torso_twist(const torch::Tensor& points);
// The twist (B) from the hip line to the shoulder line about the spine (pelvis -> neck), each
// argument (B,3); torso_twist and blazepose_torso_twist differ only in the points they pass.
torch::Tensor twist_about_spine(const torch::Tensor& pelvis, const torch::Tensor& left_hip, const torch::Tensor& right_hip,
                                const torch::Tensor& neck, const torch::Tensor& left_shoulder,
                                const torch::Tensor& right_shoulder);
// max(0, |twist| - max_twist_rad)^2: (B). Differentiable.
torch::Tensor torso_twist_loss(const torch::Tensor& smpl_joints, double max_twist_rad);

}  // namespace atu::body
