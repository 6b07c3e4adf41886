// Motion metrics as WHAM computes them (and the paper reports): per-joint and per-vertex
// position errors after subtracting each frame's pelvis (root-relative), optionally after a
// per-frame similarity (Procrustes) alignment, and the acceleration error from second
// differences. Inputs in metres; outputs in metres (and m/s^2 for acceleration at `fps`).
#pragma once

#include <torch/torch.h>

namespace atu::eval {

struct MotionErrors {
  double mpjpe = 0;     // mean joint error, pelvis aligned
  double pa_mpjpe = 0;  // after a per-frame similarity alignment of the joints
  double pve = 0;       // mean vertex error, pelvis aligned (0 without vertices)
  double accel = 0;     // mean |a_pred - a_gt| of root-relative joints over frames 1..T-2, m/s^2
  double accel_mm_per_frame2 = 0;  // the same in WHAM's unit, mm / frame^2
  // The mean |a_gt| and |a_pred| themselves (m/s^2): a track without any acceleration (a still
  // or steadily moving body) has an acceleration error of truth_accel, so accel is read against
  // it; a tracked_accel well below truth_accel says the track is smoother than the motion.
  double truth_accel = 0;
  double tracked_accel = 0;
  // Where the joint error lies (filled when a camera rotation is given): the mean |depth|
  // component and the mean image-plane component of the root-relative joint error, in the
  // camera's axes; and frame 0's MPJPE (the registration's error, tracking starts there).
  double depth_error = 0;
  double image_plane_error = 0;
  double first_frame_mpjpe = 0;
};

// joints (T,K,3), ground truth the same; vertices (T,V,3) or undefined; pelvis: the joint
// index subtracted (SMPL joint 0); cam_from_world (3,3) or undefined: the camera whose depth
// and image-plane error components are reported.
MotionErrors motion_errors(const torch::Tensor& joints, const torch::Tensor& gt_joints, const torch::Tensor& vertices,
                           const torch::Tensor& gt_vertices, double fps, int64_t pelvis = 0,
                           const torch::Tensor& cam_from_world = {});

// Each frame's best similarity (Umeyama, with scale) of x onto y, applied to x: (T,K,3).
torch::Tensor procrustes_align(const torch::Tensor& x, const torch::Tensor& y);

}  // namespace atu::eval
