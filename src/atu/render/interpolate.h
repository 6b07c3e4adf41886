// Differentiable per-pixel interpolation of vertex attributes (the renderer behind the
// paper's dense-feature term): hard z-buffer rasterization (rasterize.h) chooses the face of
// every pixel; its perspective-correct barycentrics then blend the face's vertex attributes.
// Gradients flow to the attributes and, through the barycentrics, to the vertex positions
// (not across silhouette edges: that is the soft silhouette's job).
//
// Same layering as the soft silhouette: op -> autograd function -> CPU kernel
// (interpolate_cpu.cpp); the libtorch reference lives in the test.
#pragma once

#include <torch/torch.h>

#include <vector>

#include "atu/render/camera.h"

namespace atu::render {

struct Interpolated {
  torch::Tensor image;    // (B,H,W,C) attributes, zero where empty
  torch::Tensor mask;     // (B,H,W) bool: covered pixels
  torch::Tensor face_id;  // (B,H,W) int64, -1 where empty
};

// vertices (B,V,3) world; faces (F,3) int64; cameras B or 1, each height x width;
// attributes (B,V,C) or (1,V,C) shared by the batch. Float32 or float64 throughout.
Interpolated interpolate(const torch::Tensor& vertices, const torch::Tensor& faces, const std::vector<Camera>& cameras,
                         int height, int width, const torch::Tensor& attributes, double near = 1e-3);

namespace kernels {
// pixels (B,V,2), depth (B,V), face_id (B,H,W) int64 from the rasterizer, raster_bary
// (B,H,W,3) its barycentrics (used for faces cut by the near plane, which get no position
// gradient). Returns the image (B,H,W,C).
torch::Tensor interpolate_forward_cpu(const torch::Tensor& pixels, const torch::Tensor& depth, const torch::Tensor& faces,
                                      const torch::Tensor& face_id, const torch::Tensor& raster_bary,
                                      const torch::Tensor& attributes, double near);
// Returns {d/d pixels (B,V,2), d/d depth (B,V), d/d attributes (like attributes)}.
std::vector<torch::Tensor> interpolate_backward_cpu(const torch::Tensor& grad_image, const torch::Tensor& pixels,
                                                    const torch::Tensor& depth, const torch::Tensor& faces,
                                                    const torch::Tensor& face_id, const torch::Tensor& raster_bary,
                                                    const torch::Tensor& attributes, double near);
}  // namespace kernels

}  // namespace atu::render
