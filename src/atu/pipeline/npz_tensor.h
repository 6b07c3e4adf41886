// Tensors to and from the stages' .npz files (registration.npz, tracking.npz, gt.npz): one
// reader that checks what every stage needs checked, so a damaged or foreign file is refused
// where it is read, not as a NaN three stages later.
#pragma once

#include <torch/torch.h>

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "atu/io/npy.h"

namespace atu::pipeline {

// t's values as float32 in C order, whatever its dtype, device or strides.
std::vector<float> float_values(const torch::Tensor& t);

// The array under `key` as a float32 tensor of its stored shape (a numpy scalar: shape ()),
// or of `shape` where given, which must hold as many values as stored. Every value must be
// finite. Errors (atu::Error: kBadFormat for a missing key, a text array or a wrong count,
// kBadValue for NaN or Inf) name the file, the key and `stage`.
torch::Tensor read_npz_tensor(const io::NpzArchive& npz, const std::string& key, const std::filesystem::path& path,
                              const char* stage, const std::optional<std::vector<int64_t>>& shape = std::nullopt);

}  // namespace atu::pipeline
