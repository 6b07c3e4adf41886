#include "atu/body/pose_presets.h"

#include <cmath>

#include "atu/body/joint_names.h"
#include "atu/body/point_maps.h"
#include "atu/core/error.h"

namespace atu::body {
namespace {

Eigen::Vector3f axis_angle(const Eigen::Matrix3f& r) {
  const Eigen::AngleAxisf aa(r);
  return aa.axis() * aa.angle();
}

int model_joint(const BodyModelData& m, const char* smpl_name) {
  return model_joint_of_smpl(m, smpl_joint_index(smpl_name));
}

}  // namespace

MatX3f preset_pose(const BodyModelData& m, const std::string& name) {
  MatX3f pose = MatX3f::Zero(m.num_joints(), 3);
  if (name == "rest") return pose;
  if (name != "tpose" && name != "apose" && name != "bent") {
    fail(ErrorCode::kBadValue, "pose", "", "unknown pose '{}' (rest, tpose, apose or bent)", name);
  }
  const MatX3f smpl = rest_points(m, m.smpl_joints);
  auto point = [&](const char* name) -> Eigen::Vector3f { return smpl.row(smpl_joint_index(name)).transpose(); };
  auto set = [&](const char* joint, const Eigen::Matrix3f& local) {
    const int j = model_joint(m, joint);
    if (j >= 0) pose.row(j) = axis_angle(local).transpose();
  };
  for (int side = 0; side < 2; ++side) {
    const bool left = side == 0;
    const char* shoulder = left ? "left_shoulder" : "right_shoulder";
    const char* elbow = left ? "left_elbow" : "right_elbow";
    const char* wrist = left ? "left_wrist" : "right_wrist";
    // Shoulder: the upper arm sideways (T), 45 degrees down (A) or 70 down (bent). Parents
    // are at rest, so the shoulder's local rotation is its global one.
    const Eigen::Vector3f upper = (point(elbow) - point(shoulder)).normalized();
    const float x = left ? 1.0f : -1.0f;
    const float drop = name == "tpose" ? 0.0f : (name == "apose" ? 0.785f : 1.22f);
    const Eigen::Matrix3f r_shoulder = Eigen::Quaternionf::FromTwoVectors(upper, Eigen::Vector3f(x * std::cos(drop), -std::sin(drop), 0)).toRotationMatrix();
    // Elbow: straighten the forearm along the upper arm (rest poses bend it a little), then
    // for `bent` flex it 80 degrees towards the front. Wanted global rotations are turned
    // into the local one: local = shoulder^T * global.
    const Eigen::Vector3f fore = (point(wrist) - point(elbow)).normalized();
    const Eigen::Vector3f arm = r_shoulder * upper;
    Eigen::Matrix3f r_fore = Eigen::Quaternionf::FromTwoVectors(fore, arm).toRotationMatrix();
    if (name == "bent") {
      const Eigen::Vector3f axis = arm.cross(Eigen::Vector3f(0, 0, 1)).normalized();
      r_fore = Eigen::AngleAxisf(1.4f, axis).toRotationMatrix() * r_fore;
    }
    set(shoulder, r_shoulder);
    set(elbow, r_shoulder.transpose() * r_fore);
  }
  if (name == "bent") {
    auto about_x = [](float a) { return Eigen::AngleAxisf(a, Eigen::Vector3f::UnitX()).toRotationMatrix(); };
    auto about_y = [](float a) { return Eigen::AngleAxisf(a, Eigen::Vector3f::UnitY()).toRotationMatrix(); };
    set("left_hip", about_x(-0.9f));   // thigh forward
    set("left_knee", about_x(1.4f));   // shin back
    set("right_hip", about_x(-0.2f));
    set("right_knee", about_x(0.45f));
    set("spine2", about_y(0.2f) * about_x(0.12f));
    set("neck", about_y(0.35f));
  }
  return pose;
}

}  // namespace atu::body
