#include "atu/fit/world_landmark_targets.h"

#include "atu/fit/world_angle_targets.h"

namespace atu::fit {
namespace {

// BlazePose indices; the legs' points run from the knees (25) to the toes (32).
constexpr int64_t kLeftShoulder = 11, kRightShoulder = 12, kLeftHip = 23, kRightHip = 24, kFirstBodyLandmark = 11,
                  kFirstLegLandmark = 25;
constexpr int64_t kDepth = 2;  // camera axes: +z away from the camera

torch::Tensor hip_centred(const torch::Tensor& x) {  // (...,33,3)
  return x - 0.5 * (x.select(-2, kLeftHip) + x.select(-2, kRightHip)).unsqueeze(-2);
}

// The unit vector from the hips' midpoint to the shoulders' of hip-centred points (...,33,3).
torch::Tensor spine_direction(const torch::Tensor& centred) {
  const torch::Tensor up = 0.5 * (centred.select(-2, kLeftShoulder) + centred.select(-2, kRightShoulder));
  return up / up.norm(2, -1, true).clamp_min(1e-9);
}

}  // namespace

WorldLandmarkTargets make_world_landmark_targets(const torch::Tensor& observed, const torch::Tensor& confidence,
                                                 const torch::Tensor& model0, double pose_hold_scale,
                                                 bool keep_leg_depth, int heading_window, double spine_keep) {
  torch::NoGradGuard no_grad;
  WorldLandmarkTargets out;
  torch::Tensor body_points = torch::ones({1, 33});
  body_points.slice(1, 0, kFirstBodyLandmark).zero_();
  out.confidence = (confidence * body_points).to(torch::kFloat32);
  const torch::Tensor body0 = hip_centred(model0.to(torch::kFloat32));
  const torch::Tensor observed0 = hip_centred(observed[0].to(torch::kFloat32));
  const torch::Tensor c0 = out.confidence[0].unsqueeze(1);  // (33,1)
  const double seen0 = out.confidence[0].sum().item<double>();
  out.scale = ((body0 * observed0 * c0).sum() / (observed0.pow(2) * c0).sum().clamp_min(1e-12)).item<double>();
  if (!(out.scale > 0) || seen0 < 4) return out;

  const torch::Tensor scaled = observed.to(torch::kFloat32) * out.scale;  // (T,33,3)
  const torch::Tensor seen_at_0 = (c0 > 0).to(torch::kFloat32);            // (33,1)
  const torch::Tensor bias0 = (scaled[0] - body0) * seen_at_0;            // (33,3)
  out.frame0_difference = (bias0.norm(2, 1) * out.confidence[0]).sum().item<double>() / seen0;
  // How far the pose has moved from frame 0's: the mean distance of the landmarks seen at both.
  const torch::Tensor both = out.confidence * out.confidence[0].unsqueeze(0);                  // (T,33)
  const torch::Tensor moved = (scaled - scaled[0].unsqueeze(0)).norm(2, 2);                    // (T,33)
  const torch::Tensor pose_moved = (moved * both).sum(1) / both.sum(1).clamp_min(1e-12);        // (T)
  const torch::Tensor held = torch::exp(-(pose_moved / pose_hold_scale).pow(2)).view({-1, 1, 1});  // (T,1,1)
  torch::Tensor correction = held * bias0.unsqueeze(0);  // (T,33,3)
  if (spine_keep > 0) {
    const torch::Tensor up0 = spine_direction(body0);  // (3)
    torch::Tensor along = torch::matmul(bias0, up0);   // (33) each point's frame-0 difference along the spine
    along.index_fill_(0, torch::tensor({kLeftHip, kRightHip}), 0.0);  // the origin of the centred term
    const auto seen = [&](int64_t k) { return out.confidence.select(1, k) > 0; };  // (T)
    const torch::Tensor spine_seen = seen(kLeftShoulder) & seen(kRightShoulder) & seen(kLeftHip) & seen(kRightHip);
    // (T,3) each frame's observed spine, frame 0's body's where it is unseen
    const torch::Tensor up = torch::where(spine_seen.unsqueeze(1), spine_direction(hip_centred(scaled)), up0.unsqueeze(0));
    correction = correction + (1 - held) * spine_keep * along.view({1, -1, 1}) * up.unsqueeze(1);
  }
  if (keep_leg_depth) {
    const WorldAngleTargets heading = make_world_hip_heading_targets(observed, out.confidence, heading_window);
    const torch::Tensor known = (heading.confidence > 0) & (heading.confidence[0] > 0);                   // (T)
    const torch::Tensor turned = torch::where(known, torch::cos(heading.angle - heading.angle[0]), held.view({-1}));  // (T)
    correction.slice(1, kFirstLegLandmark).select(2, kDepth).copy_(
        turned.unsqueeze(1) * bias0.slice(0, kFirstLegLandmark).select(1, kDepth).unsqueeze(0));
  }
  out.points = scaled - correction;
  return out;
}

}  // namespace atu::fit
