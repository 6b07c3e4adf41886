#include "atu/body/body_test_util.h"

#include <algorithm>

#include "atu/body/joint_names.h"
#include "atu/body/point_maps.h"
#include "atu/body/rotation.h"

namespace atu::body::testing {

std::vector<int> model_joints(const BodyModelData& model, const std::vector<std::string>& smpl_names) {
  std::vector<int> out;
  for (const std::string& name : smpl_names) {
    const int k = smpl_joint_index(name);
    Eigen::Index j;
    if (k >= 0 && model.smpl_joints.valid[k] && model.smpl_joints.from_joints.row(k).maxCoeff(&j) > 0.5f) {
      out.push_back(static_cast<int>(j));
    }
  }
  return out;
}

torch::Tensor bent_limbs(const BodyModel& model, float angle) {
  const BodyModelData& d = model.data();
  const MatX3f smpl = rest_points(d, d.smpl_joints);
  torch::Tensor pose = model.zero_pose(1);
  auto set = [&](const char* name, const Eigen::Vector3f& axis_angle) {
    const std::vector<int> j = model_joints(d, {name});
    if (j.empty()) return;
    for (int a = 0; a < 3; ++a) pose[0][j[0]][a] = axis_angle[a];
  };
  for (const char* side : {"left_", "right_"}) {
    const std::string s = side;
    const Eigen::Vector3f arm =
        (smpl.row(smpl_joint_index(s + "wrist")) - smpl.row(smpl_joint_index(s + "elbow"))).transpose().normalized();
    set((s + "elbow").c_str(), arm.cross(Eigen::Vector3f::UnitZ()).normalized() * angle);  // forearm forward
    set((s + "knee").c_str(), Eigen::Vector3f::UnitX() * angle);                              // shin back
  }
  set("left_hip", -Eigen::Vector3f::UnitX() * angle / 2);  // thigh forward
  return pose;
}

int count_inverted_faces(const BodyModel& model, const torch::Tensor& pose, const torch::Tensor& betas,
                         const std::vector<int>& only_joints) {
  const BodyModelData& d = model.data();
  const BodyOutput rest = model.forward(betas, model.zero_pose(1));
  const BodyOutput posed = model.forward(betas, pose);
  // Global rotation of each joint along the chain.
  const torch::Tensor local = axis_angle_to_matrix(pose[0]);
  std::vector<Eigen::Matrix3f> global(static_cast<size_t>(d.num_joints()));
  for (int j = 0; j < d.num_joints(); ++j) {
    Eigen::Matrix3f r;
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) r(a, b) = local[j][a][b].item<float>();
    global[j] = d.parents[j] < 0 ? r : Eigen::Matrix3f(global[d.parents[j]] * r);
  }
  const torch::Tensor rv = rest.vertices[0].contiguous(), pv = posed.vertices[0].contiguous();
  const MatX3f r = Eigen::Map<const MatX3f>(rv.data_ptr<float>(), d.num_vertices(), 3);
  const MatX3f p = Eigen::Map<const MatX3f>(pv.data_ptr<float>(), d.num_vertices(), 3);
  int inverted = 0;
  for (Eigen::Index f = 0; f < d.faces.rows(); ++f) {
    const int a = d.faces(f, 0), b = d.faces(f, 1), c = d.faces(f, 2);
    const Eigen::Vector3f n0 = (r.row(b) - r.row(a)).cross(r.row(c) - r.row(a)).transpose();
    const Eigen::Vector3f n1 = (p.row(b) - p.row(a)).cross(p.row(c) - p.row(a)).transpose();
    Eigen::Index joint;
    (d.skinning_weights.row(a) + d.skinning_weights.row(b) + d.skinning_weights.row(c)).maxCoeff(&joint);
    if (!only_joints.empty() && std::find(only_joints.begin(), only_joints.end(), static_cast<int>(joint)) == only_joints.end()) {
      continue;
    }
    if ((global[joint] * n0).dot(n1) < 0) ++inverted;
  }
  return inverted;
}

}  // namespace atu::body::testing
