#include "atu/fit/foot_contacts.h"

#include <cmath>
#include <vector>

#include "atu/core/error.h"

namespace atu::fit {

torch::Tensor foot_point_indices() {
  return torch::tensor(std::vector<int64_t>(kFootPoints.begin(), kFootPoints.end()), torch::kInt64);
}

torch::Tensor foot_contact_weights(const torch::Tensor& landmarks, double image_height, double fps, const torch::Tensor& world,
                                   const FootContactOptions& o) {
  torch::NoGradGuard no_grad;
  if (landmarks.dim() != 3 || landmarks.size(1) != 33 || landmarks.size(2) != 3 || !(image_height > 0) || !(fps > 0) ||
      !(o.still_speed > 0) || !(o.height_zone > 0)) {
    fail(ErrorCode::kBadValue, "tracking", "", "foot contacts: expected landmarks (T,33,3), a positive image height, fps and "
         "zones");
  }
  const int64_t T = landmarks.size(0);
  if (T < 2) return torch::zeros({0, 4}, torch::kFloat32);
  const torch::Tensor points = foot_point_indices();
  const torch::Tensor feet = landmarks.to(torch::kFloat64).index_select(1, points);  // (T,4,3)
  const torch::Tensor xy = feet.slice(2, 0, 2), confidence = feet.select(2, 2).clamp(0, 1);
  // Image heights per 1/30 s.
  const torch::Tensor speed = (xy.slice(0, 1) - xy.slice(0, 0, -1)).pow(2).sum(-1).sqrt() / image_height * (fps / 30.0);
  torch::Tensor weight = torch::exp(-(speed / o.still_speed).pow(2)) *
                         torch::minimum(confidence.slice(0, 1), confidence.slice(0, 0, -1));
  if (world.defined()) {
    if (world.dim() != 3 || world.size(0) != T || world.size(1) != 33 || world.size(2) != 3) {
      fail(ErrorCode::kBadValue, "tracking", "", "foot contacts: world landmarks must be (T,33,3) like the image landmarks");
    }
    const torch::Tensor y = world.to(torch::kFloat64).index_select(1, points).select(2, 1);  // (T,4), +y down
    const torch::Tensor above = std::get<0>(y.max(1, true)) - y;                               // (T,4) metres above the lowest
    const torch::Tensor low = torch::exp(-(above / o.height_zone).pow(2));
    weight = weight * torch::minimum(low.slice(0, 1), low.slice(0, 0, -1));
  }
  // A point not seen, or landmarks that are not finite, gives no weight.
  return torch::where(torch::isfinite(weight), weight, torch::zeros_like(weight)).to(torch::kFloat32);
}

}  // namespace atu::fit
