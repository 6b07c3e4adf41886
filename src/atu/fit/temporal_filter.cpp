#include "atu/fit/temporal_filter.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace atu::fit {

torch::Tensor gaussian_smooth_in_time(const torch::Tensor& x, double sigma_frames, SequenceEdges edges) {
  const int64_t T = x.size(0);
  if (!(sigma_frames > 0) || T < 2) return x;
  const int64_t radius = std::min<int64_t>(static_cast<int64_t>(std::ceil(3 * sigma_frames)), T - 1);
  std::vector<double> w;
  double sum = 0;
  for (int64_t k = -radius; k <= radius; ++k) {
    w.push_back(std::exp(-0.5 * static_cast<double>(k * k) / (sigma_frames * sigma_frames)));
    sum += w.back();
  }
  // The sequence padded by `radius` frames at both ends, then a weighted sum of shifted views.
  torch::Tensor padded;
  if (edges == SequenceEdges::kClamp) {
    const torch::Tensor idx = (torch::arange(-radius, T + radius, torch::kInt64)).clamp(0, T - 1);
    padded = x.index_select(0, idx);
  } else {
    const torch::Tensor head = 2 * x.slice(0, 0, 1) - x.slice(0, 1, radius + 1).flip({0});
    const torch::Tensor tail = 2 * x.slice(0, T - 1, T) - x.slice(0, T - 1 - radius, T - 1).flip({0});
    padded = torch::cat({head, x, tail});
  }
  torch::Tensor out = torch::zeros_like(x);
  for (int64_t k = 0; k <= 2 * radius; ++k) out = out + padded.slice(0, k, k + T) * (w[static_cast<size_t>(k)] / sum);
  return out;
}

}  // namespace atu::fit
