#include "atu/fit/world_angle_targets.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "atu/body/pose_limits.h"
#include "atu/core/median.h"

namespace atu::fit {
namespace {

constexpr int64_t kLeftShoulder = 11, kRightShoulder = 12, kLeftHip = 23, kRightHip = 24;  // BlazePose order

torch::Tensor least_confidence(const torch::Tensor& confidence, const std::vector<int64_t>& points) {  // (T)
  return std::get<0>(confidence.to(torch::kFloat64).index_select(1, torch::tensor(points, torch::kInt64)).min(1));
}

}  // namespace

WorldAngleTargets median_angle_targets(const torch::Tensor& angle_in, const torch::Tensor& confidence_in, int window) {
  torch::NoGradGuard no_grad;
  const int64_t T = angle_in.size(0);
  const torch::Tensor angle_t = angle_in.to(torch::kFloat64).contiguous(), seen_t = confidence_in.to(torch::kFloat64).contiguous();
  const double* angle = angle_t.data_ptr<double>();
  const double* seen = seen_t.data_ptr<double>();
  const auto usable = [&](int64_t t) { return seen[t] > 0 && std::isfinite(angle[t]); };

  // Unwrapped over the seen frames, so that a turn past 180 degrees stays continuous.
  std::vector<double> unwrapped(T, 0.0);
  double previous = 0;
  bool first = true;
  for (int64_t t = 0; t < T; ++t) {
    if (!usable(t)) continue;
    unwrapped[t] = previous = first ? angle[t] : previous + std::remainder(angle[t] - previous, 2 * M_PI);
    first = false;
  }

  WorldAngleTargets out;
  out.angle = torch::zeros({T}, torch::kFloat32);
  out.confidence = torch::zeros({T}, torch::kFloat32);
  const int half = std::max(0, window / 2);
  std::vector<double> values;
  for (int64_t t = 0; t < T; ++t) {
    values.clear();
    double least = 0;
    for (int64_t u = std::max<int64_t>(0, t - half); u <= std::min<int64_t>(T - 1, t + half); ++u) {
      if (!usable(u)) continue;
      least = values.empty() ? seen[u] : std::min(least, seen[u]);
      values.push_back(unwrapped[u]);
    }
    if (values.empty()) continue;
    out.angle[t] = median(values);
    out.confidence[t] = least;
  }
  return out;
}

torch::Tensor hip_heading(const torch::Tensor& points) {
  const torch::Tensor across = points.select(1, kLeftHip) - points.select(1, kRightHip);  // (B,3)
  return torch::atan2(across.select(1, 2), across.select(1, 0));
}

WorldAngleTargets make_world_twist_targets(const torch::Tensor& observed, const torch::Tensor& confidence, int window) {
  torch::NoGradGuard no_grad;
  return median_angle_targets(body::blazepose_torso_twist(observed.to(torch::kFloat64)),
                              least_confidence(confidence, {kLeftShoulder, kRightShoulder, kLeftHip, kRightHip}), window);
}

WorldAngleTargets make_world_hip_heading_targets(const torch::Tensor& observed, const torch::Tensor& confidence, int window) {
  torch::NoGradGuard no_grad;
  const torch::Tensor points = observed.to(torch::kFloat64);
  const torch::Tensor across = points.select(1, kLeftHip) - points.select(1, kRightHip);  // (T,3)
  const torch::Tensor horizontal =
      (across.select(1, 0).pow(2) + across.select(1, 2).pow(2)) / across.pow(2).sum(1).clamp_min(1e-12);
  return median_angle_targets(hip_heading(points), least_confidence(confidence, {kLeftHip, kRightHip}) * horizontal, window);
}

}  // namespace atu::fit
