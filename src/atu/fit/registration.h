// Registration at t = 0 (the paper's "SMPL Registration"): fit a body model to a humanoid
// mesh in atu's normalised frame from its triangulated BlazePose landmarks and its surface.
//
//   L = w_J L_J + w_p2p L_p2p + w_beta ||beta||^2 + w_theta L_theta + w_bend L_ex.ben. + w_limit L_limits
//
// L_theta is ||z||^2 while the pose is the prior's decoding of z, ||mu(encoder(theta))||^2 once
// it is free (RegistrationOptions::free_pose_for_surface), ||theta||^2 without a prior.
//
// L_J is the confidence-weighted squared distance between the model's 33 BlazePose points and
// the triangulated landmarks; L_p2p the mean squared distance from input vertices (a fixed
// random subset) to their nearest body vertex (k-d tree rebuilt every iteration), plus a
// tenth of the reverse direction so the body does not shrink inside the mesh. Stages, as
// fitting practice does: (1) rotation, translation and scale from the torso and limbs,
// (2) + pose, (3) + shape and surface. Adam, lr 0.01 (the paper's).
#pragma once

#include <string>
#include <vector>

#include <torch/torch.h>

#include "atu/body/body_model.h"
#include "atu/body/pose_prior.h"
#include "atu/core/matrix_types.h"
#include "atu/vision/multiview_landmarks.h"

namespace atu::fit {

struct RegistrationOptions {
  int global_iterations = 150;
  int pose_iterations = 400;
  int surface_iterations = 450;
  double learning_rate = 0.01;
  double joint_weight = 1.0;
  double p2p_weight = 100.0;  // chosen on `atu bench register` (1: 24 mm vertex error, 100: 15 mm)
  double shape_weight = 1e-5;
  double pose_weight = 1e-5;
  double bending_weight = 1e-5;
  double limit_weight = 1e-2;
  // With a prior: stages 1-2 fit the pose in the prior's latent (the landmarks alone cannot
  // tell a plausible pose from an implausible one); the surface stage then frees it, with the
  // tracker's L_theta = ||mu(encoder(theta))||^2 in place of ||z||^2, so frame 0 can match a
  // rest pose the decoder cannot produce. false keeps it in the latent throughout.
  bool free_pose_for_surface = true;
  int p2p_samples = 4000;
  uint64_t seed = 0;
};

struct StageReport {
  std::string name;
  int iterations = 0;
  std::vector<std::pair<std::string, double>> terms;  // the weighted terms at the end
};

struct Registration {
  // world (normalised frame) = scale * R * model(betas, pose) + translation
  torch::Tensor betas;            // (S)
  torch::Tensor pose;             // (J,3), pose[0] = 0
  torch::Tensor global_rotation;  // (3,3)
  torch::Tensor translation;      // (3)
  double scale = 1.0;
  MatX3f body_vertices;           // (V,3) the fitted body, normalised frame
  MatX3f body_joints;             // (24,3) its SMPL joints
  MatX3f body_landmarks;          // (33,3) its BlazePose points
  double landmark_error = 0;      // confidence-weighted mean distance to the triangulated landmarks
  double surface_error = 0;       // mean distance input vertex -> nearest body vertex
  std::vector<StageReport> stages;
};

// vertices (V,3) normalised (unit height, +Y up, facing +Z); landmarks from
// vision::triangulate_mesh_landmarks on the same vertices. prior may be null. Throws
// atu::Error (kNoResult) when fewer than the torso's four landmarks are triangulated.
Registration register_body(const body::BodyModel& model, const MatX3f& vertices, const vision::MultiViewLandmarks& landmarks,
                           const body::PosePrior* prior = nullptr, const RegistrationOptions& options = {});

}  // namespace atu::fit
