// Differentiable area-weighted unit vertex normals of a batch of meshes: each vertex's normal
// is the sum of its faces' cross products (v1 - v0) x (v2 - v0), normalised. The shading term
// renders them at every step.
//
// Written by hand (an autograd function over a CPU loop) because the libtorch expression of
// the same sum (three gathers, a cross product, three scatter-adds, a norm) runs on one
// thread and, with its backward pass, cost 27 ms for a batch of 8 meshes of 30k faces, more
// than the rest of the shading term; the loop takes a few. The libtorch expression is the
// test's reference.
#pragma once

#include <torch/torch.h>

#include <cmath>

namespace atu::render {

// vertices (B,V,3) float32 or float64; faces (F,3) int64 in [0, V). Returns (B,V,3) of the
// vertices' dtype: unit normals, differentiable in the vertices; a vertex whose faces' cross
// products sum to (near) zero gets that sum divided by 1e-12, as the reference does.
torch::Tensor vertex_normals(const torch::Tensor& vertices, const torch::Tensor& faces);

namespace kernels {
// out = a x b (3-vectors).
template <typename T>
inline void cross3(const T* a, const T* b, T* out) {
  out[0] = a[1] * b[2] - a[2] * b[1];
  out[1] = a[2] * b[0] - a[0] * b[2];
  out[2] = a[0] * b[1] - a[1] * b[0];
}

// The gradient through scale * u, u = s / max(|s|, min_length), of a loss with gradient g
// there: scale (g - u (u . g)) / |s|, or scale g / min_length below the clamp.
template <typename T>
inline void unit_vector_backward(const T* s, const T* g, T scale, T min_length, T* out) {
  const T length = std::sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2]);
  if (length < min_length) {
    for (int k = 0; k < 3; ++k) out[k] = scale * g[k] / min_length;
    return;
  }
  const T u[3] = {s[0] / length, s[1] / length, s[2] / length};
  const T along = u[0] * g[0] + u[1] * g[1] + u[2] * g[2];
  for (int k = 0; k < 3; ++k) out[k] = scale * (g[k] - u[k] * along) / length;
}

// Returns {unit normals (B,V,3), the unnormalised sums (B,V,3)}.
std::vector<torch::Tensor> vertex_normals_forward_cpu(const torch::Tensor& vertices, const torch::Tensor& faces);
// grad (B,V,3) of the unit normals -> the vertices' gradient (B,V,3).
torch::Tensor vertex_normals_backward_cpu(const torch::Tensor& grad, const torch::Tensor& vertices, const torch::Tensor& faces,
                                          const torch::Tensor& sums);
}  // namespace kernels

}  // namespace atu::render
