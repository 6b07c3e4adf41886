// Per-frame body parameters of a tracked sequence (the paper's MLP_theta, MLP_R, MLP_T):
// residuals to the registration at t = 0,
//   theta_t = theta_0 + d_theta(t),  R_t = exp(d_r(t)) R_0,  T_t = T_0 + d_T(t),
// predicted either by shallow MLPs of a sinusoidal encoding of the frame index (the paper's
// method: neighbouring frames share weights, which smooths and fills in frames the data
// misses) or stored per frame ("Opt. Parameters" and the per-frame baseline). The last
// layers start at zero, so every frame starts at the registration exactly.
#pragma once

#include <torch/torch.h>

namespace atu::fit {

enum class TrajectoryKind { kMlp, kPerFrame };

struct TrajectoryOptions {
  TrajectoryKind kind = TrajectoryKind::kMlp;
  int encoding = 64;  // sin and cos of encoding/2 frequencies, log-spaced up to Nyquist
  int hidden = 128;   // the paper's; 256 tracked the walk, jump and boxing 1.1 mm worse (docs/tracking-history.md)
  int layers = 4;     // linear layers per MLP
  // Frame 0 stays the registration throughout (the MLPs predict f(t) - f(0); the per-frame
  // table has no row for it): the video's first frame is the conditioning render, which the
  // 16-view registration fits better than one view can.
  bool pin_first_frame = true;
  // The MLPs' outputs are multiplied by this: Adam moves each of the last layer's `hidden`
  // weights by about the learning rate per step, so an unscaled output jumps by ~hidden * lr
  // radians in one step (0.6 rad at 128 and 1e-2, measured as a still video drifting).
  double output_scale = 0.05;
};

struct TrajectoryOutput {
  torch::Tensor pose_delta;      // (B,J,3), root row zero (the root turns through rotation)
  torch::Tensor rotation_delta;  // (B,3) axis-angle
  torch::Tensor translation_delta;  // (B,3)
};

class TrajectoryImpl : public torch::nn::Module {
 public:
  TrajectoryImpl(int frames, int joints, const TrajectoryOptions& options);
  // frames (B) int64 indices -> residuals.
  TrajectoryOutput forward(const torch::Tensor& frames);
  // (B,encoding) encoding of frame indices; exposed for tests.
  torch::Tensor encode(const torch::Tensor& frames) const;
  int frames() const { return frames_; }
  // Per-frame parameters only: the tables set to `residuals` of every frame (pose_delta (T,J,3)
  // float32, its root row ignored; rotation_delta (T,3); translation_delta (T,3)), e.g. the MLPs'
  // output, for a per-frame fit that starts where theirs ended.
  void set_per_frame(const TrajectoryOutput& residuals);

 private:
  torch::nn::Sequential make_mlp(int out);
  int frames_, joints_;
  TrajectoryOptions options_;
  torch::Tensor frequencies_;  // (encoding/2)
  torch::nn::Sequential pose_{nullptr}, rotation_{nullptr}, translation_{nullptr};
  torch::Tensor pose_table_, rotation_table_, translation_table_;  // kPerFrame
};
TORCH_MODULE(Trajectory);

}  // namespace atu::fit
