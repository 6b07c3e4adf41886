#include "atu/pipeline/npz_tensor.h"

#include <cmath>

#include "atu/core/error.h"

namespace atu::pipeline {

std::vector<float> float_values(const torch::Tensor& t) {
  const torch::Tensor c = t.detach().to(torch::kCPU, torch::kFloat32).contiguous();
  return std::vector<float>(c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
}

torch::Tensor read_npz_tensor(const io::NpzArchive& npz, const std::string& key, const std::filesystem::path& path,
                              const char* stage, const std::optional<std::vector<int64_t>>& shape) {
  const io::NpyArray& a = io::require(npz, key, path);
  std::vector<float> v = a.values<float>(path.string() + ":" + key);
  const std::vector<int64_t> sizes = shape ? *shape : a.shape;
  int64_t n = 1;
  for (int64_t s : sizes) n *= s;
  if (static_cast<int64_t>(v.size()) != n) {
    fail(ErrorCode::kBadFormat, stage, path.string(), "'{}' has {} values, expected {}", key, v.size(), n);
  }
  for (float x : v) {
    if (!std::isfinite(x)) fail(ErrorCode::kBadValue, stage, path.string(), "'{}' holds NaN or Inf", key);
  }
  return torch::from_blob(v.data(), sizes, torch::kFloat32).clone();
}

}  // namespace atu::pipeline
