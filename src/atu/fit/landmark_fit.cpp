#include "atu/fit/landmark_fit.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "atu/core/error.h"
#include "atu/core/median.h"

namespace atu::fit {

LandmarkFit measure_landmark_fit(const torch::Tensor& projected, const torch::Tensor& observed, const torch::Tensor& valid,
                                 double image_height, double poor_threshold, double min_confidence) {
  if (projected.dim() != 3 || projected.size(2) != 2 || observed.dim() != 3 || observed.size(2) != 3 ||
      projected.size(0) != observed.size(0) || projected.size(1) != observed.size(1) || valid.numel() != observed.size(1)) {
    fail(ErrorCode::kBadValue, "tracking", "", "landmark fit: projected must be (T,K,2), observed (T,K,3) and valid (K), got {}, {}, {}",
         fmt::join(projected.sizes(), "x"), fmt::join(observed.sizes(), "x"), fmt::join(valid.sizes(), "x"));
  }
  const int64_t T = projected.size(0), K = projected.size(1);
  const torch::Tensor distance = (projected.detach().to(torch::kFloat32) - observed.slice(2, 0, 2).to(torch::kFloat32))
                                     .norm(2, 2)
                                     .div(image_height)
                                     .contiguous();  // (T,K)
  const torch::Tensor weight =
      (observed.select(2, 2).to(torch::kFloat32) * valid.to(torch::kFloat32).view({1, K})).contiguous();  // (T,K)
  const auto d = distance.accessor<float, 2>();
  const auto w = weight.accessor<float, 2>();
  LandmarkFit fit;
  fit.error = torch::full({T}, -1.0f);
  auto e = fit.error.accessor<float, 1>();
  std::vector<double> values;
  for (int64_t t = 0; t < T; ++t) {
    std::vector<double> seen;
    for (int64_t k = 0; k < K; ++k) {
      if (w[t][k] >= min_confidence && std::isfinite(d[t][k])) seen.push_back(d[t][k]);
    }
    if (static_cast<int>(seen.size()) < kMinFitLandmarks) continue;
    const double m = median(std::move(seen));
    e[t] = static_cast<float>(m);
    values.push_back(m);
    if (m > poor_threshold) fit.poor.push_back(static_cast<int>(t));
  }
  fit.measured = static_cast<int>(values.size());
  if (!values.empty()) {
    fit.median = median(values);
    std::sort(values.begin(), values.end());
    fit.worst = values.back();
    fit.p90 = values[static_cast<size_t>(std::ceil(0.9 * values.size())) - 1];
  }
  return fit;
}

std::string frame_runs(const std::vector<int>& frames, int max_runs) {
  std::string out;
  int runs = 0;
  for (size_t i = 0; i < frames.size();) {
    size_t j = i;
    while (j + 1 < frames.size() && frames[j + 1] == frames[j] + 1) ++j;
    if (runs == max_runs) {
      out += ", ...";
      break;
    }
    if (!out.empty()) out += ", ";
    out += j == i ? fmt::format("{}", frames[i]) : fmt::format("{}-{}", frames[i], frames[j]);
    ++runs;
    i = j + 1;
  }
  return out;
}

}  // namespace atu::fit
