#include "atu/fit/landmark_calibration.h"

#include <array>

#include "atu/core/error.h"

namespace atu::fit {
namespace {

// A limb landmark and the two landmarks whose image direction its bias follows (BlazePose order).
struct LimbLandmark {
  int64_t point, from, to;
};
constexpr std::array<LimbLandmark, 18> kLimbLandmarks = {{
    {13, 11, 13}, {14, 12, 14},                                // elbows: the upper arms
    {15, 13, 15}, {16, 14, 16},                                // wrists: the forearms
    {17, 15, 19}, {19, 15, 19}, {21, 15, 19},                  // left pinky, index, thumb: the hand
    {18, 16, 20}, {20, 16, 20}, {22, 16, 20},                  // right
    {25, 23, 25}, {26, 24, 26},                                // knees: the thighs
    {27, 25, 27}, {28, 26, 28},                                // ankles: the shins
    {29, 27, 31}, {31, 27, 31}, {30, 28, 32}, {32, 28, 32}}};  // heels, toes: the feet
constexpr double kShortestLimbPx = 2.0;

}  // namespace

torch::Tensor calibrated_landmarks(const torch::Tensor& observed, const torch::Tensor& model_px, const torch::Tensor& use,
                                   bool follow_limbs) {
  torch::NoGradGuard no_grad;
  if (observed.dim() != 3 || observed.size(1) != 33 || observed.size(2) != 3 || observed.size(0) < 1 ||
      model_px.sizes() != torch::IntArrayRef({33, 2}) || use.sizes() != torch::IntArrayRef({33})) {
    fail(ErrorCode::kBadValue, "tracking", "", "landmark calibration: expected landmarks (T,33,3) with T >= 1, the model's "
         "frame-0 landmarks (33,2) and a mask (33)");
  }
  const torch::Tensor xy = observed.slice(2, 0, 2).to(torch::kFloat64);  // (T,33,2)
  const torch::Tensor seen = observed.select(2, 2) > 0;                  // (T,33)
  const torch::Tensor bias0 = (xy[0] - model_px.to(torch::kFloat64)) * use.to(torch::kFloat64).unsqueeze(1);  // (33,2)
  torch::Tensor bias = bias0.unsqueeze(0).repeat({observed.size(0), 1, 1});  // (T,33,2)
  if (follow_limbs) {
    for (const LimbLandmark& l : kLimbLandmarks) {
      const torch::Tensor limb = xy.select(1, l.to) - xy.select(1, l.from);  // (T,2)
      const torch::Tensor length = limb.norm(2, 1);                           // (T)
      const double length0 = length[0].item<double>();
      if (!(seen[0][l.from].item<bool>() && seen[0][l.to].item<bool>()) || !(length0 >= kShortestLimbPx)) continue;
      const torch::Tensor along = limb / length.clamp_min(1e-9).unsqueeze(1);                  // (T,2) unit
      const torch::Tensor across = torch::stack({-along.select(1, 1), along.select(1, 0)}, 1);  // (T,2) unit
      const double a0 = (bias0[l.point] * along[0]).sum().item<double>();
      const double c0 = (bias0[l.point] * across[0]).sum().item<double>();
      const torch::Tensor followed = (a0 * length / length0).unsqueeze(1) * along + c0 * across;  // (T,2)
      const torch::Tensor ok = (seen.select(1, l.from) & seen.select(1, l.to) & (length >= kShortestLimbPx)).unsqueeze(1);
      bias.select(1, l.point).copy_(torch::where(ok, followed, bias.select(1, l.point)));
    }
  }
  torch::Tensor out = observed.clone();
  out.slice(2, 0, 2).sub_(bias.to(observed.scalar_type()));
  return out;
}

}  // namespace atu::fit
