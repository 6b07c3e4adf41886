// Differentiable projection of batched vertices through atu's pinhole cameras (camera.h),
// the first step of the differentiable renderers: autograd carries gradients from pixel
// coordinates back to world positions, so the hand-written kernels only work in 2D.
#pragma once

#include <torch/torch.h>

#include <vector>

#include "atu/render/camera.h"

namespace atu::render {

struct Projected {
  torch::Tensor pixels;  // (B,V,2) pixel coordinates (x right, y down), same dtype as input
  torch::Tensor depth;   // (B,V) camera-frame z
};

// vertices (B,V,3) world frame; cameras: one per batch element, or one for all.
Projected project_vertices(const torch::Tensor& vertices, const std::vector<Camera>& cameras);

// (B,3,3) rotations and (B,3) translations of the cameras, for custom projections.
torch::Tensor cam_from_world_rotations(const std::vector<Camera>& cameras, int64_t batch, const torch::TensorOptions& options);

}  // namespace atu::render
