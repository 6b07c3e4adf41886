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

// The model-independent points of a posed body, world frame.
struct BodyKeypoints {
  torch::Tensor joints;     // (B,J,3) the model's own joints
  torch::Tensor smpl;       // (B,24,3) SMPL joints; undefined when the model has no SMPL map
  torch::Tensor blazepose;  // (B,33,3) BlazePose landmarks; undefined when it has no BlazePose map
};

class BodyModel {
 public:
  explicit BodyModel(BodyModelData data, torch::Dtype dtype = torch::kFloat32,
                     torch::Device device = torch::kCPU);

  const BodyModelData& data() const { return data_; }
  int num_vertices() const { return data_.num_vertices(); }
  int num_joints() const { return data_.num_joints(); }
  int num_shapes() const { return data_.num_shapes(); }
  torch::TensorOptions options() const { return all_vertices_.template_vertices.options(); }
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
  BodyKeypoints keypoints_of(const BodyOutput& output) const;

  // The keypoints of forward(...) without the mesh: only the vertices the SMPL and BlazePose
  // maps read are skinned (a few dozen of ~15k), and the rest joints come from the joint
  // regressor applied to the shape basis beforehand. Same inputs and gradients as forward;
  // for fits on keypoints alone (the tracker's landmark warm-up), several times cheaper.
  BodyKeypoints keypoints(const torch::Tensor& betas, const torch::Tensor& pose, const torch::Tensor& global_rotation = {},
                          const torch::Tensor& translation = {}, const torch::Tensor& scale = {}) const;
  // (24) / (33) bool: which of those points the model defines.
  torch::Tensor smpl_joints_valid() const { return smpl_valid_; }
  torch::Tensor blazepose_valid() const { return blazepose_valid_; }

  // Zero parameters for a batch: betas (B,S), pose (B,J,3).
  torch::Tensor zero_betas(int64_t batch) const;
  torch::Tensor zero_pose(int64_t batch) const;

  // (K) int64: the vertices keypoints() skins.
  const torch::Tensor& keypoint_vertices() const { return keypoint_vertices_; }

 private:
  // Per-vertex skinning data of all vertices or of a subset.
  struct SkinningSet {
    torch::Tensor template_vertices;  // (K,3)
    torch::Tensor shape_dirs_t;       // (S,3K)
    torch::Tensor pose_dirs_t;        // (9(J-1),3K) or undefined
    torch::Tensor weights;            // (K,J)
  };
  // Checks the inputs' shapes; (B,J,3,3) local rotations.
  torch::Tensor rotations_of(const torch::Tensor& betas, const torch::Tensor& pose) const;
  // Skinned vertices (B,K,3) and joints (B,J,3) in the model frame, from the set's rest
  // vertices (B,K,3), rotations (B,J,3,3) and rest joints (B,J,3).
  BodyOutput skin(const SkinningSet& set, const torch::Tensor& rest_vertices, const torch::Tensor& rotations,
                  const torch::Tensor& joints0) const;
  BodyOutput to_world(BodyOutput model_frame, const torch::Tensor& global_rotation, const torch::Tensor& translation,
                      const torch::Tensor& scale) const;

  BodyModelData data_;
  SkinningSet all_vertices_;        // K = V
  torch::Tensor joint_regressor_;   // (J,V)
  torch::Tensor faces_;             // (F,3) int64
  std::vector<int64_t> parents_;
  torch::Tensor smpl_from_joints_, smpl_from_vertices_, smpl_valid_;
  torch::Tensor blaze_from_joints_, blaze_from_vertices_, blazepose_valid_;
  // keypoints(): the vertices the maps read, their skinning data, the maps' columns for them,
  // and the joint regressor applied to the template (J,3) and to the shape basis (S,3J).
  torch::Tensor keypoint_vertices_;
  SkinningSet keypoint_set_;
  torch::Tensor smpl_from_keypoint_vertices_, blaze_from_keypoint_vertices_;
  torch::Tensor regressed_template_, regressed_shape_dirs_t_;
};

}  // namespace atu::body
