#include "atu/fit/trajectory.h"

#include <cmath>

#include "atu/core/error.h"

namespace atu::fit {

TrajectoryImpl::TrajectoryImpl(int frames, int joints, const TrajectoryOptions& options)
    : frames_(frames), joints_(joints), options_(options) {
  if (options.kind == TrajectoryKind::kPerFrame) {
    pose_table_ = register_parameter("pose_table", torch::zeros({frames, joints - 1, 3}));
    rotation_table_ = register_parameter("rotation_table", torch::zeros({frames, 3}));
    translation_table_ = register_parameter("translation_table", torch::zeros({frames, 3}));
    return;
  }
  // Frequencies (cycles over the sequence) from 1/4 to the Nyquist rate of the frame grid.
  const int n = options.encoding / 2;
  const double lowest = 0.25, highest = std::max(1.0, frames / 2.0);
  std::vector<float> f(static_cast<size_t>(n));
  for (int k = 0; k < n; ++k) {
    const double t = n > 1 ? static_cast<double>(k) / (n - 1) : 0.0;
    f[k] = static_cast<float>(2 * M_PI * lowest * std::pow(highest / lowest, t));
  }
  frequencies_ = register_buffer("frequencies", torch::tensor(f));
  pose_ = register_module("pose_mlp", make_mlp((joints - 1) * 3));
  rotation_ = register_module("rotation_mlp", make_mlp(3));
  translation_ = register_module("translation_mlp", make_mlp(3));
}

torch::nn::Sequential TrajectoryImpl::make_mlp(int out) {
  torch::nn::Sequential mlp;
  int in = options_.encoding;
  for (int l = 0; l + 1 < options_.layers; ++l) {
    mlp->push_back(torch::nn::Linear(in, options_.hidden));
    mlp->push_back(torch::nn::ReLU());
    in = options_.hidden;
  }
  torch::nn::Linear last(in, out);
  torch::NoGradGuard no_grad;
  last->weight.zero_();
  last->bias.zero_();
  mlp->push_back(last);
  return mlp;
}

torch::Tensor TrajectoryImpl::encode(const torch::Tensor& frames) const {
  const torch::Tensor t = frames.to(torch::kFloat32) / std::max(1, frames_ - 1);  // [0,1]
  const torch::Tensor phase = t.unsqueeze(1) * frequencies_.unsqueeze(0);
  return torch::cat({phase.sin(), phase.cos()}, 1);
}

void TrajectoryImpl::set_per_frame(const TrajectoryOutput& r) {
  if (options_.kind != TrajectoryKind::kPerFrame) {
    fail(ErrorCode::kInternal, "tracking", "", "set_per_frame on an MLP trajectory");
  }
  const std::vector<int64_t> pose{frames_, joints_, 3}, three{frames_, 3};
  if (!r.pose_delta.defined() || r.pose_delta.sizes().vec() != pose || !r.rotation_delta.defined() ||
      r.rotation_delta.sizes().vec() != three || !r.translation_delta.defined() || r.translation_delta.sizes().vec() != three) {
    fail(ErrorCode::kBadValue, "tracking", "", "per-frame residuals must be ({},{},3), ({},3) and ({},3)", frames_, joints_,
         frames_, frames_);
  }
  torch::NoGradGuard no_grad;
  pose_table_.copy_(r.pose_delta.slice(1, 1));
  rotation_table_.copy_(r.rotation_delta);
  translation_table_.copy_(r.translation_delta);
}

TrajectoryOutput TrajectoryImpl::forward(const torch::Tensor& frames) {
  TrajectoryOutput out;
  const int64_t B = frames.size(0);
  torch::Tensor body_delta;
  if (options_.kind == TrajectoryKind::kPerFrame) {
    body_delta = pose_table_.index_select(0, frames);
    out.rotation_delta = rotation_table_.index_select(0, frames);
    out.translation_delta = translation_table_.index_select(0, frames);
    if (options_.pin_first_frame) {
      const torch::Tensor keep = (frames != 0).to(torch::kFloat32);
      body_delta = body_delta * keep.view({B, 1, 1});
      out.rotation_delta = out.rotation_delta * keep.view({B, 1});
      out.translation_delta = out.translation_delta * keep.view({B, 1});
    }
  } else {
    torch::Tensor index = frames;
    if (options_.pin_first_frame) index = torch::cat({frames, torch::zeros({1}, torch::kInt64)});
    const torch::Tensor e = encode(index);
    const double k = options_.output_scale;
    torch::Tensor pose = pose_->forward(e) * k, rotation = rotation_->forward(e) * k, translation = translation_->forward(e) * k;
    if (options_.pin_first_frame) {
      pose = pose.slice(0, 0, B) - pose.slice(0, B);
      rotation = rotation.slice(0, 0, B) - rotation.slice(0, B);
      translation = translation.slice(0, 0, B) - translation.slice(0, B);
    }
    body_delta = pose.view({B, joints_ - 1, 3});
    out.rotation_delta = rotation;
    out.translation_delta = translation;
  }
  out.pose_delta = torch::cat({torch::zeros({B, 1, 3}, body_delta.options()), body_delta}, 1);
  return out;
}

}  // namespace atu::fit
