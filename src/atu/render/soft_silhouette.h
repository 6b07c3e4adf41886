// Differentiable soft silhouettes (the paper's silhouette term, after PyTorch3D's
// SoftSilhouetteShader): for every pixel,
//   p_k = sigmoid(-d_k / sigma),   alpha = 1 - prod_k (1 - p_k),
// d_k the signed squared distance in pixels from the pixel centre to face k (negative
// inside), over the faces within the blur band where p_k >= epsilon. No depth order enters,
// so no top-K buffer: candidate (pixel, face) pairs come triangle-major from each face's
// bounding box grown by the band (PyTorch3D's CPU path visits every face for every pixel).
//
// Layering as in PyTorch3D: this op -> autograd function -> dispatcher -> CPU kernel
// (soft_silhouette_cpu.cpp; a CUDA kernel would sit beside it). The slow pure-libtorch
// reference lives in the test.
#pragma once

#include <torch/torch.h>

#include <vector>

#include "atu/render/camera.h"

namespace atu::render {

struct SoftSilhouetteOptions {
  // Squared pixels. 3.7 px^2 is PyTorch3D's default sigma = 1e-4 (NDC^2) at a 384-pixel short side.
  double sigma = 3.7;
  double epsilon = 1e-4;  // smallest probability kept: band = sqrt(sigma * ln(1/epsilon - 1))
  double near = 1e-3;     // faces with a vertex closer than this (camera z) are left out
};

// vertices (B,V,3) float32/float64 world; faces (F,3) int64; cameras: B or 1, each
// height x width. Returns alpha (B,H,W), differentiable with respect to vertices.
// needed (B,H,W) bool, optional: the pixels whose alpha the caller uses. Only they are
// computed (exactly as without it); the others are 0 and pass no gradient. A loss whose
// gradient vanishes on most pixels (silhouette_mismatch: wherever the hard render already
// agrees with the mask) costs a fraction of the full image this way.
torch::Tensor soft_silhouette(const torch::Tensor& vertices, const torch::Tensor& faces, const std::vector<Camera>& cameras,
                              int height, int width, const SoftSilhouetteOptions& options = {},
                              const torch::Tensor& needed = {});

// The 2D op the above projects into: pixels (B,V,2) pixel coordinates, valid (B,V) bool
// (vertex in front of the near plane). Returns alpha (B,H,W), differentiable w.r.t. pixels.
torch::Tensor soft_silhouette_2d(const torch::Tensor& pixels, const torch::Tensor& valid, const torch::Tensor& faces,
                                 int height, int width, double sigma, double epsilon, const torch::Tensor& needed = {});

namespace kernels {
// The CPU kernel's instruction sets: the float32 lane code runs 8 lanes (AVX2) or 4 (SSE2);
// float64, and CPUs with neither, the scalar loops. Results agree to float32 round-off (the
// forward pass to the last bit between the two lane widths).
enum class Simd { kScalar, kSse2, kAvx2 };
Simd widest_simd();  // the widest this build and this CPU support

// CPU kernel. Returns {alpha (B,H,W), keep (B,H,W) = prod(1 - p)} for the backward pass;
// needed (B,H,W) bool or undefined (all), as soft_silhouette's. Pixels not needed have keep 0.
std::vector<torch::Tensor> soft_silhouette_forward_cpu(const torch::Tensor& pixels, const torch::Tensor& valid,
                                                       const torch::Tensor& faces, int height, int width, double sigma,
                                                       double epsilon, const torch::Tensor& needed = {},
                                                       Simd simd = widest_simd());
// Gradient with respect to pixels (B,V,2) given d loss / d alpha (B,H,W). Only pixels with a
// gradient and an unsaturated keep are visited (the others add nothing).
torch::Tensor soft_silhouette_backward_cpu(const torch::Tensor& grad_alpha, const torch::Tensor& keep,
                                           const torch::Tensor& pixels, const torch::Tensor& valid, const torch::Tensor& faces,
                                           double sigma, double epsilon, Simd simd = widest_simd());
}  // namespace kernels

}  // namespace atu::render
