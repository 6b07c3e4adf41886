#include "atu/body/body_model.h"

#include "atu/body/rotation.h"
#include "atu/core/error.h"

namespace atu::body {
namespace {

torch::Tensor to_tensor(const MatXf& m, torch::Dtype dtype, torch::Device device) {
  return torch::from_blob(const_cast<float*>(m.data()), {m.rows(), m.cols()}, torch::kFloat32)
      .to(device, dtype)
      .clone();
}

torch::Tensor valid_tensor(const PointMap& map, torch::Device device) {
  std::vector<uint8_t> v(map.valid.begin(), map.valid.end());
  return torch::from_blob(v.data(), {static_cast<int64_t>(v.size())}, torch::kUInt8).to(device).to(torch::kBool).clone();
}

// The points (B,K,3) of a point map: from_joints (K,J) times joints plus from_vertices (K,V')
// times the output's vertices (all of them, or the keypoint subset they were skinned for).
torch::Tensor map_points(const torch::Tensor& from_joints, const torch::Tensor& from_vertices, const BodyOutput& output) {
  return torch::matmul(from_joints, output.joints) + torch::matmul(from_vertices, output.vertices);
}

}  // namespace

BodyModel::BodyModel(BodyModelData data, torch::Dtype dtype, torch::Device device) : data_(std::move(data)) {
  data_.validate();
  const int64_t v = data_.num_vertices();
  all_vertices_.template_vertices =
      torch::from_blob(data_.template_vertices.data(), {v, 3}, torch::kFloat32).to(device, dtype).clone();
  all_vertices_.shape_dirs_t = to_tensor(data_.shape_directions, dtype, device).t().contiguous();
  if (data_.pose_correctives.size() > 0) all_vertices_.pose_dirs_t = to_tensor(data_.pose_correctives, dtype, device).t().contiguous();
  all_vertices_.weights = to_tensor(data_.skinning_weights, dtype, device);
  joint_regressor_ = to_tensor(data_.joint_regressor, dtype, device);
  faces_ = torch::from_blob(data_.faces.data(), {data_.faces.rows(), 3}, torch::kInt32).to(device, torch::kInt64).clone();
  parents_.assign(data_.parents.begin(), data_.parents.end());
  if (data_.smpl_joints.size() > 0) {
    smpl_from_joints_ = to_tensor(data_.smpl_joints.from_joints, dtype, device);
    smpl_from_vertices_ = to_tensor(data_.smpl_joints.from_vertices, dtype, device);
    smpl_valid_ = valid_tensor(data_.smpl_joints, device);
  }
  if (data_.blazepose.size() > 0) {
    blaze_from_joints_ = to_tensor(data_.blazepose.from_joints, dtype, device);
    blaze_from_vertices_ = to_tensor(data_.blazepose.from_vertices, dtype, device);
    blazepose_valid_ = valid_tensor(data_.blazepose, device);
  }

  // keypoints(): the vertices with a non-zero column in either map.
  std::vector<int64_t> used;
  for (int64_t i = 0; i < v; ++i) {
    const bool smpl = data_.smpl_joints.size() > 0 && data_.smpl_joints.from_vertices.col(i).any();
    const bool blaze = data_.blazepose.size() > 0 && data_.blazepose.from_vertices.col(i).any();
    if (smpl || blaze) used.push_back(i);
  }
  keypoint_vertices_ = torch::tensor(used, torch::kInt64).to(device);
  const int64_t s = num_shapes();
  // Column c of a (.,3V) basis for vertex i, axis a is 3i + a.
  const torch::Tensor columns = (keypoint_vertices_.unsqueeze(1) * 3 + torch::arange(3, keypoint_vertices_.options())).reshape({-1});
  keypoint_set_.template_vertices = all_vertices_.template_vertices.index_select(0, keypoint_vertices_);
  keypoint_set_.shape_dirs_t = all_vertices_.shape_dirs_t.index_select(1, columns);
  if (all_vertices_.pose_dirs_t.defined()) keypoint_set_.pose_dirs_t = all_vertices_.pose_dirs_t.index_select(1, columns);
  keypoint_set_.weights = all_vertices_.weights.index_select(0, keypoint_vertices_);
  if (smpl_from_vertices_.defined()) smpl_from_keypoint_vertices_ = smpl_from_vertices_.index_select(1, keypoint_vertices_);
  if (blaze_from_vertices_.defined()) blaze_from_keypoint_vertices_ = blaze_from_vertices_.index_select(1, keypoint_vertices_);
  regressed_template_ = torch::matmul(joint_regressor_, all_vertices_.template_vertices);                  // (J,3)
  regressed_shape_dirs_t_ = torch::matmul(joint_regressor_, all_vertices_.shape_dirs_t.t().reshape({v, 3 * s}))  // (J,3S)
                                .view({-1, 3, s})
                                .permute({2, 0, 1})
                                .reshape({s, -1});  // (S,3J)
}

torch::Tensor BodyModel::zero_betas(int64_t batch) const { return torch::zeros({batch, num_shapes()}, options()); }
torch::Tensor BodyModel::zero_pose(int64_t batch) const { return torch::zeros({batch, num_joints(), 3}, options()); }

BodyOutput BodyModel::rest(const torch::Tensor& betas) const {
  const int64_t b = betas.size(0);
  BodyOutput out;
  out.vertices = all_vertices_.template_vertices.unsqueeze(0) + torch::matmul(betas, all_vertices_.shape_dirs_t).view({b, -1, 3});
  out.joints = torch::matmul(joint_regressor_, out.vertices);
  return out;
}

torch::Tensor BodyModel::rotations_of(const torch::Tensor& betas, const torch::Tensor& pose) const {
  const int64_t b = betas.size(0);
  const int64_t nj = num_joints();
  if (betas.dim() != 2 || betas.size(1) != num_shapes()) {
    fail(ErrorCode::kBadValue, "body model", data_.name, "betas must be (B,{}), got {}", num_shapes(), c10::str(betas.sizes()));
  }
  torch::Tensor rotations;
  if (pose.dim() == 3 && pose.size(1) == nj && pose.size(2) == 3) {
    rotations = axis_angle_to_matrix(pose);
  } else if (pose.dim() == 4 && pose.size(1) == nj && pose.size(2) == 3 && pose.size(3) == 3) {
    rotations = pose;
  } else {
    fail(ErrorCode::kBadValue, "body model", data_.name, "pose must be (B,{},3) or (B,{},3,3), got {}", nj, nj, c10::str(pose.sizes()));
  }
  if (pose.size(0) != b) fail(ErrorCode::kBadValue, "body model", data_.name, "pose and betas differ in batch size");
  return rotations;
}

BodyOutput BodyModel::skin(const SkinningSet& set, const torch::Tensor& rest_vertices, const torch::Tensor& rotations,
                           const torch::Tensor& joints0) const {
  const int64_t b = rest_vertices.size(0);
  const int64_t nj = num_joints();
  torch::Tensor posed = rest_vertices;
  if (set.pose_dirs_t.defined()) {
    const torch::Tensor eye = torch::eye(3, options());
    const torch::Tensor feature = (rotations.narrow(1, 1, nj - 1) - eye).reshape({b, -1});
    posed = posed + torch::matmul(feature, set.pose_dirs_t).view({b, -1, 3});
  }

  // Kinematic chain: global rotation and position of each joint.
  std::vector<torch::Tensor> global_r(static_cast<size_t>(nj)), global_t(static_cast<size_t>(nj));
  for (int64_t j = 0; j < nj; ++j) {
    const torch::Tensor r = rotations.select(1, j);     // (B,3,3)
    const torch::Tensor p = joints0.select(1, j);       // (B,3)
    const int64_t parent = parents_[j];
    if (parent < 0) {
      global_r[j] = r;
      global_t[j] = p;
    } else {
      const torch::Tensor offset = p - joints0.select(1, parent);
      global_r[j] = torch::matmul(global_r[parent], r);
      global_t[j] = global_t[parent] + torch::matmul(global_r[parent], offset.unsqueeze(-1)).squeeze(-1);
    }
  }
  const torch::Tensor gr = torch::stack(global_r, 1);  // (B,J,3,3)
  const torch::Tensor gt = torch::stack(global_t, 1);  // (B,J,3)
  // Skinning transforms remove the rest position: x -> G_r (x - j0) + G_t.
  const torch::Tensor skin_t = gt - torch::matmul(gr, joints0.unsqueeze(-1)).squeeze(-1);  // (B,J,3)
  const torch::Tensor blended_r = torch::matmul(set.weights, gr.reshape({b, nj, 9})).view({b, -1, 3, 3});  // (B,K,3,3)
  const torch::Tensor blended_t = torch::matmul(set.weights, skin_t);                                     // (B,K,3)
  return {torch::matmul(blended_r, posed.unsqueeze(-1)).squeeze(-1) + blended_t, gt};
}

BodyOutput BodyModel::to_world(BodyOutput out, const torch::Tensor& global_rotation, const torch::Tensor& translation,
                               const torch::Tensor& scale) const {
  if (global_rotation.defined()) {
    out.vertices = torch::matmul(out.vertices, global_rotation.transpose(1, 2));
    out.joints = torch::matmul(out.joints, global_rotation.transpose(1, 2));
  }
  if (scale.defined()) {
    const torch::Tensor s = scale.reshape({-1, 1, 1});
    out.vertices = out.vertices * s;
    out.joints = out.joints * s;
  }
  if (translation.defined()) {
    out.vertices = out.vertices + translation.unsqueeze(1);
    out.joints = out.joints + translation.unsqueeze(1);
  }
  return out;
}

BodyOutput BodyModel::forward(const torch::Tensor& betas, const torch::Tensor& pose, const torch::Tensor& global_rotation,
                              const torch::Tensor& translation, const torch::Tensor& scale) const {
  const torch::Tensor rotations = rotations_of(betas, pose);
  const BodyOutput rest_shape = rest(betas);
  return to_world(skin(all_vertices_, rest_shape.vertices, rotations, rest_shape.joints), global_rotation, translation, scale);
}

BodyKeypoints BodyModel::keypoints(const torch::Tensor& betas, const torch::Tensor& pose, const torch::Tensor& global_rotation,
                                   const torch::Tensor& translation, const torch::Tensor& scale) const {
  const torch::Tensor rotations = rotations_of(betas, pose);
  const int64_t b = betas.size(0);
  const torch::Tensor rest_vertices =
      keypoint_set_.template_vertices.unsqueeze(0) + torch::matmul(betas, keypoint_set_.shape_dirs_t).view({b, -1, 3});
  const torch::Tensor joints0 = regressed_template_.unsqueeze(0) + torch::matmul(betas, regressed_shape_dirs_t_).view({b, -1, 3});
  const BodyOutput out = to_world(skin(keypoint_set_, rest_vertices, rotations, joints0), global_rotation, translation, scale);
  BodyKeypoints k;
  k.joints = out.joints;
  if (smpl_from_joints_.defined()) k.smpl = map_points(smpl_from_joints_, smpl_from_keypoint_vertices_, out);
  if (blaze_from_joints_.defined()) k.blazepose = map_points(blaze_from_joints_, blaze_from_keypoint_vertices_, out);
  return k;
}

BodyKeypoints BodyModel::keypoints_of(const BodyOutput& output) const {
  BodyKeypoints k;
  k.joints = output.joints;
  if (smpl_from_joints_.defined()) k.smpl = smpl_joints(output);
  if (blaze_from_joints_.defined()) k.blazepose = blazepose_landmarks(output);
  return k;
}

torch::Tensor BodyModel::smpl_joints(const BodyOutput& output) const {
  if (!smpl_from_joints_.defined()) fail(ErrorCode::kInternal, "body model", data_.name, "no SMPL joint map");
  return map_points(smpl_from_joints_, smpl_from_vertices_, output);
}

torch::Tensor BodyModel::blazepose_landmarks(const BodyOutput& output) const {
  if (!blaze_from_joints_.defined()) fail(ErrorCode::kInternal, "body model", data_.name, "no BlazePose map");
  return map_points(blaze_from_joints_, blaze_from_vertices_, output);
}

}  // namespace atu::body
