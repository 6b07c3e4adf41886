// vertex_normals (vertex_normals.h): autograd function and CPU kernel. The backward pass,
// for u = s / |s| and s the sum of the vertex's face vectors n_f = e1 x e2 (e1 = v1 - v0,
// e2 = v2 - v0):
//   dL/ds = (g - u (u . g)) / |s|                  (g / 1e-12 where |s| < 1e-12: the clamp)
//   dL/dn_f = sum of dL/ds over the face's corners
//   dL/de1 = e2 x dL/dn_f,  dL/de2 = dL/dn_f x e1,  dL/dv0 = -(dL/de1 + dL/de2).
// Images of the batch are independent: the work is split over them.
#include "atu/render/vertex_normals.h"

#include <ATen/Parallel.h>

#include <cmath>

#include "atu/core/error.h"

namespace atu::render {
namespace kernels {
namespace {

constexpr double kMinLength = 1e-12;  // the reference's clamp_min

// A face's corners in one image's vertices and its edges from the first corner.
template <typename T>
struct FaceEdges {
  const int64_t* corner;  // (3) vertex indices
  T e1[3], e2[3];
  FaceEdges(const T* vertices, const int64_t* face) : corner(face) {
    const T* p0 = vertices + face[0] * 3;
    const T* p1 = vertices + face[1] * 3;
    const T* p2 = vertices + face[2] * 3;
    for (int k = 0; k < 3; ++k) {
      e1[k] = p1[k] - p0[k];
      e2[k] = p2[k] - p0[k];
    }
  }
};

}  // namespace

std::vector<torch::Tensor> vertex_normals_forward_cpu(const torch::Tensor& vertices, const torch::Tensor& faces) {
  const int64_t B = vertices.size(0), V = vertices.size(1), F = faces.size(0);
  torch::Tensor sums = torch::zeros_like(vertices);
  torch::Tensor unit = torch::empty_like(vertices);
  AT_DISPATCH_FLOATING_TYPES(vertices.scalar_type(), "vertex_normals_forward_cpu", [&] {
    using T = scalar_t;
    const T* vert = vertices.data_ptr<T>();
    const int64_t* face = faces.data_ptr<int64_t>();
    T* sum = sums.data_ptr<T>();
    T* out = unit.data_ptr<T>();
    at::parallel_for(0, B, 1, [&](int64_t b0, int64_t b1) {
      for (int64_t b = b0; b < b1; ++b) {
        const T* v = vert + b * V * 3;
        T* s = sum + b * V * 3;
        for (int64_t f = 0; f < F; ++f) {
          const FaceEdges<T> e(v, face + f * 3);
          T n[3];
          cross3(e.e1, e.e2, n);
          for (int k = 0; k < 3; ++k) {
            T* sk = s + e.corner[k] * 3;
            sk[0] += n[0];
            sk[1] += n[1];
            sk[2] += n[2];
          }
        }
        T* o = out + b * V * 3;
        for (int64_t i = 0; i < V; ++i) {
          const T* si = s + i * 3;
          const T length = std::max<T>(std::sqrt(si[0] * si[0] + si[1] * si[1] + si[2] * si[2]), static_cast<T>(kMinLength));
          for (int k = 0; k < 3; ++k) o[i * 3 + k] = si[k] / length;
        }
      }
    });
  });
  return {unit, sums};
}

torch::Tensor vertex_normals_backward_cpu(const torch::Tensor& grad, const torch::Tensor& vertices, const torch::Tensor& faces,
                                          const torch::Tensor& sums) {
  const int64_t B = vertices.size(0), V = vertices.size(1), F = faces.size(0);
  torch::Tensor grad_vertices = torch::zeros_like(vertices);
  AT_DISPATCH_FLOATING_TYPES(vertices.scalar_type(), "vertex_normals_backward_cpu", [&] {
    using T = scalar_t;
    const T* vert = vertices.data_ptr<T>();
    const T* g = grad.data_ptr<T>();
    const T* sum = sums.data_ptr<T>();
    const int64_t* face = faces.data_ptr<int64_t>();
    T* gv_all = grad_vertices.data_ptr<T>();
    at::parallel_for(0, B, 1, [&](int64_t b0, int64_t b1) {
      std::vector<T> grad_sum(static_cast<size_t>(V) * 3);
      for (int64_t b = b0; b < b1; ++b) {
        const T* v = vert + b * V * 3;
        const T* gb = g + b * V * 3;
        const T* s = sum + b * V * 3;
        T* gv = gv_all + b * V * 3;
        for (int64_t i = 0; i < V; ++i) {
          unit_vector_backward(s + i * 3, gb + i * 3, static_cast<T>(1), static_cast<T>(kMinLength), grad_sum.data() + i * 3);
        }
        for (int64_t f = 0; f < F; ++f) {
          const FaceEdges<T> e(v, face + f * 3);
          const int64_t* c = e.corner;
          T gn[3] = {0, 0, 0};
          for (int k = 0; k < 3; ++k) {
            const T* gs = grad_sum.data() + c[k] * 3;
            gn[0] += gs[0];
            gn[1] += gs[1];
            gn[2] += gs[2];
          }
          T g1[3], g2[3];
          cross3(e.e2, gn, g1);
          cross3(gn, e.e1, g2);
          T* q0 = gv + c[0] * 3;
          T* q1 = gv + c[1] * 3;
          T* q2 = gv + c[2] * 3;
          for (int k = 0; k < 3; ++k) {
            q1[k] += g1[k];
            q2[k] += g2[k];
            q0[k] -= g1[k] + g2[k];
          }
        }
      }
    });
  });
  return grad_vertices;
}

}  // namespace kernels

namespace {

using torch::autograd::AutogradContext;
using torch::autograd::tensor_list;

class VertexNormalsFunction : public torch::autograd::Function<VertexNormalsFunction> {
 public:
  static torch::Tensor forward(AutogradContext* ctx, const torch::Tensor& vertices, const torch::Tensor& faces) {
    if (vertices.is_cuda()) fail(ErrorCode::kUnsupported, "vertex normals", "", "this build has no CUDA kernel for vertex normals");
    const auto out = kernels::vertex_normals_forward_cpu(vertices, faces);
    ctx->save_for_backward({vertices, faces, out[1]});
    return out[0];
  }

  static tensor_list backward(AutogradContext* ctx, tensor_list grad_outputs) {
    const auto s = ctx->get_saved_variables();
    return {kernels::vertex_normals_backward_cpu(grad_outputs[0].contiguous(), s[0], s[1], s[2]), torch::Tensor()};
  }
};

}  // namespace

torch::Tensor vertex_normals(const torch::Tensor& vertices, const torch::Tensor& faces) {
  if (vertices.dim() != 3 || vertices.size(2) != 3 || !vertices.is_floating_point()) {
    fail(ErrorCode::kBadValue, "vertex normals", "", "vertices must be (B,V,3) float32 or float64, not {} {}",
         c10::str(vertices.sizes()), c10::toString(vertices.scalar_type()));
  }
  if (faces.dim() != 2 || faces.size(1) != 3 || faces.scalar_type() != torch::kInt64) {
    fail(ErrorCode::kBadValue, "vertex normals", "", "faces must be (F,3) int64");
  }
  if (faces.numel() > 0) {
    const int64_t lo = faces.min().item<int64_t>(), hi = faces.max().item<int64_t>();
    if (lo < 0 || hi >= vertices.size(1)) {
      fail(ErrorCode::kBadValue, "vertex normals", "", "faces index vertices {}..{}, the mesh has {}", lo, hi, vertices.size(1));
    }
  }
  return VertexNormalsFunction::apply(vertices.contiguous(), faces.contiguous());
}

}  // namespace atu::render
