// The differentiable body model: linear blend skinning with shape blend shapes, optional pose
// correctives and the standard kinematic chain (Loper et al. 2015), batched in libtorch.
//
//   rest      = template + shape_directions * beta
//   joints0   = joint_regressor * rest
//   posed     = rest + pose_correctives * (R_j - I for j > 0)        (when the model has them)
//   G_j       = G_parent(j) [R_j | joints0_j - joints0_parent(j)]   (kinematic chain)
//   vertex_v  = sum_j weights(v,j) G_j [I | -joints0_j] posed_v
//   world     = scale * global_rotation * model + translation
#pragma once

#include <torch/torch.h>

#include "atu/body/body_model_data.h"

namespace atu::body {

struct BodyOutput {
  torch::Tensor vertices;  // (B,V,3) world frame
  torch::Tensor joints;    // (B,J,3) world frame, the model's own joints
};

class BodyModel {
 public:
  explicit BodyModel(BodyModelData data, torch::Dtype dtype = torch::kFloat32,
                     torch::Device device = torch::kCPU);

  const BodyModelData& data() const { return data_; }
  int num_vertices() const { return data_.num_vertices(); }
  int num_joints() const { return data_.num_joints(); }
  int num_shapes() const { return data_.num_shapes(); }
  torch::TensorOptions options() const { return template_.options(); }
  const torch::Tensor& faces() const { return faces_; }  // (F,3) int64

  // betas (B,S); pose (B,J,3) axis-angle or (B,J,3,3) matrices, local to each parent;
  // global_rotation (B,3,3), translation (B,3) and scale (B) may be undefined tensors
  // (identity, zero, one). All in the model's dtype; differentiable in every input.
  BodyOutput forward(const torch::Tensor& betas, const torch::Tensor& pose, const torch::Tensor& global_rotation = {},
                     const torch::Tensor& translation = {}, const torch::Tensor& scale = {}) const;

  // Rest shape only: (B,V,3) vertices and (B,J,3) joints for betas (B,S).
  BodyOutput rest(const torch::Tensor& betas) const;

  // Model-independent points of an output: (B,24,3) SMPL joints, (B,33,3) BlazePose landmarks.
  torch::Tensor smpl_joints(const BodyOutput& output) const;
  torch::Tensor blazepose_landmarks(const BodyOutput& output) const;
  // (24) / (33) bool: which of those points the model defines.
  torch::Tensor smpl_joints_valid() const { return smpl_valid_; }
  torch::Tensor blazepose_valid() const { return blazepose_valid_; }

  // Zero parameters for a batch: betas (B,S), pose (B,J,3).
  torch::Tensor zero_betas(int64_t batch) const;
  torch::Tensor zero_pose(int64_t batch) const;

 private:
  BodyModelData data_;
  torch::Tensor template_;          // (V,3)
  torch::Tensor shape_dirs_t_;      // (S,3V)
  torch::Tensor pose_dirs_t_;       // (9(J-1),3V) or undefined
  torch::Tensor joint_regressor_;   // (J,V)
  torch::Tensor weights_;           // (V,J)
  torch::Tensor faces_;             // (F,3) int64
  std::vector<int64_t> parents_;
  torch::Tensor smpl_from_joints_, smpl_from_vertices_, smpl_valid_;
  torch::Tensor blaze_from_joints_, blaze_from_vertices_, blazepose_valid_;
};

}  // namespace atu::body
