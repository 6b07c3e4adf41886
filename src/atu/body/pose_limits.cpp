#include "atu/body/pose_limits.h"

#include <cmath>

#include "atu/body/joint_names.h"
#include "atu/body/point_maps.h"

namespace atu::body {
namespace {

// Largest rotation of each SMPL joint relative to its parent, degrees: generous bounds
// (ranges of motion in the orthopaedic literature plus margin) that only catch the
// impossible, such as a head turned backwards or a spine folded in half.
double max_angle_deg(int smpl) {
  switch (smpl) {
    case 1: case 2: return 140;    // hips
    case 4: case 5: return 160;    // knees
    case 7: case 8: return 70;     // ankles
    case 10: case 11: return 60;   // toes
    case 3: case 6: case 9: return 50;  // spine segments
    case 12: return 60;            // neck
    case 15: return 60;            // head on the neck
    case 13: case 14: return 45;   // collars
    case 16: case 17: return 170;  // shoulders
    case 18: case 19: return 160;  // elbows
    case 20: case 21: return 100;  // wrists
    case 22: case 23: return 90;   // hands
    default: return 180;
  }
}

}  // namespace

PoseLimits make_pose_limits(const BodyModelData& model) {
  PoseLimits limits;
  const MatX3f joints = model.joint_regressor * model.template_vertices;
  std::vector<float> axes;
  const struct {
    const char* joint;
    const char* child;
    float flex_z;  // +1: the child swings forward, -1: backwards
  } hinges[] = {{"left_elbow", "left_wrist", 1.0f}, {"right_elbow", "right_wrist", 1.0f},
                {"left_knee", "left_ankle", -1.0f}, {"right_knee", "right_ankle", -1.0f}};
  for (const auto& h : hinges) {
    const int j = model_joint_of_smpl(model, smpl_joint_index(h.joint));
    const int c = model_joint_of_smpl(model, smpl_joint_index(h.child));
    if (j < 0 || c < 0) continue;
    const Eigen::Vector3f bone = (joints.row(c) - joints.row(j)).transpose().normalized();
    // Rotating `bone` about bone x flex moves it towards flex.
    const Eigen::Vector3f axis = bone.cross(Eigen::Vector3f(0, 0, h.flex_z)).normalized();
    limits.hinge_joints.push_back(j);
    axes.insert(axes.end(), {axis.x(), axis.y(), axis.z()});
  }
  limits.hinge_axes = torch::from_blob(axes.data(), {static_cast<int64_t>(limits.hinge_joints.size()), 3}).clone();
  limits.max_angle = torch::full({model.num_joints()}, static_cast<float>(M_PI));
  for (int s = 0; s < kSmplJointCount; ++s) {
    const int j = model_joint_of_smpl(model, s);
    if (j >= 0) limits.max_angle[j] = static_cast<float>(max_angle_deg(s) * M_PI / 180.0);
  }
  return limits;
}

torch::Tensor hinge_flexion(const PoseLimits& limits, const torch::Tensor& pose) {
  const torch::Tensor index = torch::tensor(std::vector<int64_t>(limits.hinge_joints.begin(), limits.hinge_joints.end()),
                                            torch::TensorOptions().dtype(torch::kInt64).device(pose.device()));
  const torch::Tensor hinge_pose = pose.index_select(1, index);  // (B,H,3)
  return (hinge_pose * limits.hinge_axes.to(pose.options()).unsqueeze(0)).sum(2);
}

torch::Tensor extreme_bending_loss(const PoseLimits& limits, const torch::Tensor& pose) {
  const torch::Tensor backwards = torch::relu(-hinge_flexion(limits, pose));  // (B,H)
  return (torch::exp(backwards) - 1 - backwards).sum(1);
}

torch::Tensor joint_limit_loss(const PoseLimits& limits, const torch::Tensor& pose) {
  const torch::Tensor angle = (pose.pow(2).sum(2) + 1e-12).sqrt();  // (B,J)
  return torch::relu(angle - limits.max_angle.to(pose.options()).unsqueeze(0)).pow(2).sum(1);
}

torch::Tensor twist_about_spine(const torch::Tensor& pelvis, const torch::Tensor& left_hip, const torch::Tensor& right_hip,
                                const torch::Tensor& neck, const torch::Tensor& left_shoulder,
                                const torch::Tensor& right_shoulder) {
  const torch::Tensor spine = torch::nn::functional::normalize(
      neck - pelvis, torch::nn::functional::NormalizeFuncOptions().dim(1).eps(1e-9));
  const auto across_spine = [&](const torch::Tensor& v) { return v - (v * spine).sum(1, true) * spine; };
  const torch::Tensor hips = across_spine(left_hip - right_hip);
  const torch::Tensor shoulders = across_spine(left_shoulder - right_shoulder);
  return torch::atan2((spine * torch::cross(hips, shoulders, 1)).sum(1), (hips * shoulders).sum(1));
}

torch::Tensor torso_twist(const torch::Tensor& smpl_joints) {
  const auto [kSmplPelvis, kSmplLeftHip, kSmplRightHip, kSmplNeck, kSmplLeftShoulder, kSmplRightShoulder] =
      kTorsoTwistSmplJoints;
  const auto joint = [&](int k) { return smpl_joints.select(1, k); };  // (B,3)
  return twist_about_spine(joint(kSmplPelvis), joint(kSmplLeftHip), joint(kSmplRightHip), joint(kSmplNeck),
                           joint(kSmplLeftShoulder), joint(kSmplRightShoulder));
}

torch::Tensor blazepose_torso_twist(const torch::Tensor& points) {
  constexpr int64_t kLeftShoulder = 11, kRightShoulder = 12, kLeftHip = 23, kRightHip = 24;  // BlazePose order
  const auto point = [&](int64_t k) { return points.select(1, k); };  // (B,3)
  return twist_about_spine(0.5 * (point(kLeftHip) + point(kRightHip)), point(kLeftHip), point(kRightHip),
                           0.5 * (point(kLeftShoulder) + point(kRightShoulder)), point(kLeftShoulder),
                           point(kRightShoulder));
}

torch::Tensor torso_twist_loss(const torch::Tensor& smpl_joints, double max_twist_rad) {
  return torch::relu(torso_twist(smpl_joints).abs() - max_twist_rad).pow(2);
}

}  // namespace atu::body
