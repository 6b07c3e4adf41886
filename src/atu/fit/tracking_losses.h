// The data and regularisation terms of video tracking (the paper's eq. loss_t=t), as small
// differentiable functions of batched tensors so the tracker, the per-frame baseline and the
// tests share them.
#pragma once

#include <torch/torch.h>

#include "atu/core/matrix_types.h"

namespace atu::fit {

// Geman-McClure reprojection term (eq. landmarks_2d): rho(r) = r^2 / (r^2 + sigma^2) of the
// pixel distance r divided by the image height, weighted by confidence and averaged over the
// confident points. projected (B,K,2), observed (B,K,2) pixels, confidence (B,K) (0: no
// observation, e.g. a frame without a person). Zero when nothing is observed.
torch::Tensor geman_mcclure_landmarks(const torch::Tensor& projected, const torch::Tensor& observed,
                                      const torch::Tensor& confidence, double image_height, double sigma);

// Geman-McClure term on hip-centred 3D landmarks: rho(r) = r^2 / (r^2 + sigma^2) of the
// distance r (body heights) between model (B,K,3) and observed (B,K,3) points, each set first
// centred on the midpoint of its points left_hip and right_hip, weighted by confidence (B,K)
// and averaged over the confident points. Zero when nothing is observed. With dead_zone > 0
// (body heights) rho takes r - dead_zone instead, and zero within it: the term then leaves
// alone what lies within the targets' bias and pulls only on points far off. point_zones (K),
// when defined, gives each point its own zone instead (body heights, >= 0).
torch::Tensor geman_mcclure_centred_3d(const torch::Tensor& model, const torch::Tensor& observed,
                                       const torch::Tensor& confidence, int64_t left_hip, int64_t right_hip, double sigma,
                                       double dead_zone = 0, const torch::Tensor& point_zones = {});

// Angle term beyond a zone: of e = max(0, |wrap(angle - target)| - zone) per frame, e^2, or
// with sigma > 0 the Geman-McClure e^2 / (e^2 + sigma^2), weighted by confidence and averaged
// over the confident frames; wrap takes the difference into (-pi, pi]. angle (B) radians
// (differentiable), target (B), confidence (B); zone, sigma radians. Zero when nothing is
// observed. The tracker's torso-angle terms on BlazePose's 3D landmarks: with sigma 30 degrees
// a target turned by half a revolution (BlazePose's left and right swapped for some frames)
// pulls about 300 times less than e^2 would and 60 times less than a target 30 degrees off.
torch::Tensor angle_beyond_zone(const torch::Tensor& angle, const torch::Tensor& target, const torch::Tensor& confidence,
                                double zone, double sigma = 0);

// Floor penetration: of e = max(0, (floor - y) / height - tolerance) per point, y the points'
// height (component `up_axis` of points (B,K,3)), the mean of e^2 over the points. floor and
// height in the points' units, tolerance in heights. The tracker's floor term (not in the
// paper): its feet may not sink below the frame-0 feet's floor, which a single view cannot
// tell from a foot set back along its camera ray.
torch::Tensor floor_penetration(const torch::Tensor& points, double floor, double height, double tolerance, int64_t up_axis = 1);

// Still points: the squared displacement of points (B,K,3) of B consecutive frames from frame
// t to t+1, in units of `height` (the points' units per body height), weighted by still (B-1,K)
// in [0,1] and averaged over the B-1 pairs and K points. The tracker's still-feet term (not in
// the paper), with fit::foot_contact_weights: a planted foot stays where it is. Zero for B < 2.
torch::Tensor weighted_displacement(const torch::Tensor& points, const torch::Tensor& still, double height);

// Mean binary cross-entropy between a soft silhouette alpha (B,H,W) and a target mask in
// [0,1] (B,H,W) (eq. silhouette), with alpha clamped away from 0 and 1.
torch::Tensor silhouette_bce(const torch::Tensor& alpha, const torch::Tensor& target);

// The silhouette term on a debiased silhouette: the mean over pixels of (a - target)^2, where
// a has the values of the hard render `hard` (B,H,W) in {0,1} and the gradient of the soft
// silhouette `soft` (B,H,W); target (B,H,W) in [0,1]. Only pixels where the hard mask and the
// target differ pull on the mesh, by 2 (hard - target) d soft. Not BCE: on 0/1 values BCE
// needs its clamp, whose gradient is zero there (the tracker's silhouette term had none).
torch::Tensor silhouette_mismatch(const torch::Tensor& soft, const torch::Tensor& hard, const torch::Tensor& target);

// Mean squared first difference along dim 0 of a sequence x (T,...) of consecutive frames
// (eq. temporal_reg); zero for a single frame.
torch::Tensor temporal_difference(const torch::Tensor& x);

// Mean squared second difference along dim 0 (x_{t+1} - 2 x_t + x_{t-1}) of a sequence x
// (T,...) of consecutive frames; zero for fewer than three frames.
torch::Tensor temporal_acceleration(const torch::Tensor& x);

// As-rigid-as-possible energy of deformed (B,V,3) against rest (V,3) over edges (E,2):
// mean over directed edges of |e'_ij - R_i e_ij|^2, R_i the best rotation of vertex i's
// one-ring (local step, computed without gradient by a polar decomposition).
class ArapEnergy {
 public:
  ArapEnergy(const MatX3f& rest_vertices, const MatX3i& faces);
  torch::Tensor operator()(const torch::Tensor& deformed) const;
  // R_i (B,V,3,3) for deformed (B,V,3); exposed for tests.
  torch::Tensor rotations(const torch::Tensor& deformed) const;

 private:
  torch::Tensor from_, to_;  // (E) int64 directed edges, both directions
  torch::Tensor rest_edges_;  // (E,3)
  int64_t vertices_ = 0;
};

// Orthogonal polar factor of each 3x3 matrix m (N,3,3) by Newton's iteration
// X <- (X + X^-T) / 2, inverses in closed form. Written by hand: torch's batched 3x3 inverse
// and SVD run one LAPACK call per matrix, far slower for 10^5 matrices.
torch::Tensor polar_rotation(const torch::Tensor& m, int iterations = 8);

}  // namespace atu::fit
