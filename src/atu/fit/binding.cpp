#include "atu/fit/binding.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <deque>

#include <ATen/Parallel.h>

#include "atu/core/error.h"
#include "atu/core/log.h"
#include "atu/geometry/closest_point.h"
#include "atu/geometry/triangle_mesh.h"
#include "atu/render/vertex_normals.h"

namespace atu::fit {
namespace {

Eigen::Vector3f face_normal(const MatX3f& v, const MatX3i& f, int face) {
  const Eigen::Vector3f a = v.row(f(face, 0)).transpose(), b = v.row(f(face, 1)).transpose(), c = v.row(f(face, 2)).transpose();
  const Eigen::Vector3f n = (b - a).cross(c - a);
  const float len = n.norm();
  return len > 0 ? Eigen::Vector3f(n / len) : Eigen::Vector3f::UnitY();
}

// Barycentrics of the projection of p on the plane of the face, and the signed offset.
void project_on_face(const Eigen::Vector3f& p, const MatX3f& v, const MatX3i& f, int face, Eigen::Vector3f& gamma,
                     float& offset) {
  const Eigen::Vector3f a = v.row(f(face, 0)).transpose(), b = v.row(f(face, 1)).transpose(), c = v.row(f(face, 2)).transpose();
  const Eigen::Vector3f n = face_normal(v, f, face);
  offset = (p - a).dot(n);
  const Eigen::Vector3f q = p - offset * n;
  const Eigen::Vector3f v0 = b - a, v1 = c - a, v2 = q - a;
  const float d00 = v0.dot(v0), d01 = v0.dot(v1), d11 = v1.dot(v1), d20 = v2.dot(v0), d21 = v2.dot(v1);
  const float denom = d00 * d11 - d01 * d01;
  if (!(std::abs(denom) > 0)) {
    gamma = {1, 0, 0};
    offset = (p - a).norm();
    return;
  }
  const float beta = (d11 * d20 - d01 * d21) / denom, g = (d00 * d21 - d01 * d20) / denom;
  gamma = {1 - beta - g, beta, g};
}

}  // namespace

Binding bind_mesh(const MatX3f& mesh_vertices, const MatX3i& mesh_faces, const MatX3f& body_vertices,
                  const MatX3i& body_faces, const BindingOptions& options) {
  const Eigen::Index V = mesh_vertices.rows();
  const geometry::ClosestPointQuery query(body_vertices, body_faces);
  Binding b;
  b.face.assign(static_cast<size_t>(V), -1);
  b.barycentric.resize(V, 3);
  b.offset.assign(static_cast<size_t>(V), 0.0f);
  const MatX3f normals = geometry::vertex_normals(mesh_vertices, mesh_faces);
  std::vector<float> distance(static_cast<size_t>(V));
  std::vector<char> outlier(static_cast<size_t>(V), 0);
  int opposite = 0;
  std::array<int, 6> angle_histogram{};  // 0-15, 15-30, 30-45, 45-90, 90-135, 135-180 degrees
  const float cos_limit = std::cos(options.max_normal_angle_deg * static_cast<float>(M_PI) / 180.0f);
  for (Eigen::Index v = 0; v < V; ++v) {
    const Eigen::Vector3f p = mesh_vertices.row(v).transpose();
    const geometry::ClosestPoint c = query.query(p);
    b.face[v] = c.face;
    Eigen::Vector3f gamma;
    project_on_face(p, body_vertices, body_faces, c.face, gamma, b.offset[v]);
    b.barycentric.row(v) = gamma.transpose();
    distance[v] = c.distance;
    if (c.distance > options.max_distance) {
      outlier[v] = 1;
      ++b.filtered_distance;
    } else {
      const float cos_angle = normals.row(v).dot(face_normal(body_vertices, body_faces, c.face).transpose());
      const float degrees = std::acos(std::clamp(cos_angle, -1.0f, 1.0f)) * 180.0f / static_cast<float>(M_PI);
      ++angle_histogram[degrees < 45 ? static_cast<size_t>(degrees / 15) : std::min<size_t>(5, 2 + static_cast<size_t>(degrees / 45))];
      if (cos_angle < 0) ++opposite;
      if (cos_angle < cos_limit) {
        outlier[v] = 1;
        ++b.filtered_normal;
      }
    }
  }
  spdlog::debug("binding: normal angles 0-15 {}, 15-30 {}, 30-45 {}, 45-90 {}, 90-135 {}, 135-180 {}", angle_histogram[0],
                angle_histogram[1], angle_histogram[2], angle_histogram[3], angle_histogram[4], angle_histogram[5]);
  // Neighbourhood statistics of the distances over each vertex's one-ring.
  std::vector<std::vector<int>> ring(static_cast<size_t>(V));
  for (Eigen::Index f = 0; f < mesh_faces.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      ring[mesh_faces(f, k)].push_back(mesh_faces(f, (k + 1) % 3));
      ring[mesh_faces(f, k)].push_back(mesh_faces(f, (k + 2) % 3));
    }
  }
  for (Eigen::Index v = 0; v < V; ++v) {
    if (outlier[v] || ring[v].size() < 4) continue;
    double sum = 0, sum2 = 0;
    for (int u : ring[v]) {
      sum += distance[u];
      sum2 += double(distance[u]) * distance[u];
    }
    const double mean = sum / ring[v].size();
    const double sd = std::sqrt(std::max(0.0, sum2 / ring[v].size() - mean * mean));
    if (distance[v] > mean + options.neighbour_sigmas * sd + 1e-4) {
      outlier[v] = 2;
      ++b.filtered_neighbourhood;
    }
  }
  // Outliers: the face of the nearest inlier along the mesh graph, re-projected.
  std::vector<int> source(static_cast<size_t>(V), -1);
  std::deque<int> queue;
  for (Eigen::Index v = 0; v < V; ++v) {
    if (!outlier[v]) {
      source[v] = static_cast<int>(v);
      queue.push_back(static_cast<int>(v));
    }
  }
  while (!queue.empty()) {
    const int v = queue.front();
    queue.pop_front();
    for (int u : ring[v]) {
      if (source[u] < 0) {
        source[u] = source[v];
        queue.push_back(u);
      }
    }
  }
  for (Eigen::Index v = 0; v < V; ++v) {
    if (!outlier[v] || source[v] < 0) continue;  // a component without inliers keeps its own face
    b.face[v] = b.face[source[v]];
    Eigen::Vector3f gamma;
    project_on_face(mesh_vertices.row(v).transpose(), body_vertices, body_faces, b.face[v], gamma, b.offset[v]);
    b.barycentric.row(v) = gamma.transpose();
    ++b.rebound;
  }
  spdlog::info("binding: {} vertices; filtered {} by distance, {} by normal angle ({} facing away), {} by "
               "neighbourhood; {} rebound through inlier neighbours",
               V, b.filtered_distance, b.filtered_normal, opposite, b.filtered_neighbourhood, b.rebound);
  return b;
}

namespace kernels {
namespace {

constexpr double kMinNormal = 1e-12;  // the reference's clamp_min on the face normal's length

// The face's corners a, b, c of image b's body, its edges and its normal n = (b - a) x (c - a).
template <typename T>
struct BoundFace {
  const T* corner[3];
  T e1[3], e2[3], n[3], length;
  BoundFace(const T* body, const int64_t* corners) {
    for (int k = 0; k < 3; ++k) corner[k] = body + corners[k] * 3;
    for (int k = 0; k < 3; ++k) {
      e1[k] = corner[1][k] - corner[0][k];
      e2[k] = corner[2][k] - corner[0][k];
    }
    render::kernels::cross3(e1, e2, n);
    length = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
  }
};

}  // namespace

torch::Tensor apply_binding_forward_cpu(const torch::Tensor& body_vertices, const torch::Tensor& corners,
                                        const torch::Tensor& gamma, const torch::Tensor& offset) {
  const int64_t B = body_vertices.size(0), Vb = body_vertices.size(1), V = corners.size(0);
  torch::Tensor out = torch::empty({B, V, 3}, body_vertices.options());
  AT_DISPATCH_FLOATING_TYPES(body_vertices.scalar_type(), "apply_binding_forward_cpu", [&] {
    using T = scalar_t;
    const T* body = body_vertices.data_ptr<T>();
    const int64_t* cs = corners.data_ptr<int64_t>();
    const T* gm = gamma.data_ptr<T>();
    const T* d = offset.data_ptr<T>();
    T* o = out.data_ptr<T>();
    at::parallel_for(0, B * V, 2048, [&](int64_t i0, int64_t i1) {
      for (int64_t i = i0; i < i1; ++i) {
        const int64_t b = i / V, v = i % V;
        const BoundFace<T> f(body + b * Vb * 3, cs + v * 3);
        const T length = std::max<T>(f.length, static_cast<T>(kMinNormal));
        const T* g = gm + v * 3;
        for (int k = 0; k < 3; ++k) {
          o[i * 3 + k] = g[0] * f.corner[0][k] + g[1] * f.corner[1][k] + g[2] * f.corner[2][k] + f.n[k] / length * d[v];
        }
      }
    });
  });
  return out;
}

torch::Tensor apply_binding_backward_cpu(const torch::Tensor& grad, const torch::Tensor& body_vertices,
                                         const torch::Tensor& corners, const torch::Tensor& gamma, const torch::Tensor& offset) {
  const int64_t B = body_vertices.size(0), Vb = body_vertices.size(1), V = corners.size(0);
  torch::Tensor grad_body = torch::zeros_like(body_vertices);
  AT_DISPATCH_FLOATING_TYPES(body_vertices.scalar_type(), "apply_binding_backward_cpu", [&] {
    using T = scalar_t;
    const T* body = body_vertices.data_ptr<T>();
    const T* gr = grad.data_ptr<T>();
    const int64_t* cs = corners.data_ptr<int64_t>();
    const T* gm = gamma.data_ptr<T>();
    const T* d = offset.data_ptr<T>();
    T* gb_all = grad_body.data_ptr<T>();
    // Vertices of one image share body vertices: the work is split over images.
    at::parallel_for(0, B, 1, [&](int64_t b0, int64_t b1) {
      for (int64_t b = b0; b < b1; ++b) {
        T* gb = gb_all + b * Vb * 3;
        for (int64_t v = 0; v < V; ++v) {
          const int64_t* c = cs + v * 3;
          const BoundFace<T> f(body + b * Vb * 3, c);
          const T* g = gr + (b * V + v) * 3;
          const T* w = gm + v * 3;
          for (int corner = 0; corner < 3; ++corner) {
            T* q = gb + c[corner] * 3;
            for (int k = 0; k < 3; ++k) q[k] += w[corner] * g[k];
          }
          // Through the unit normal u = n / |n| (n / 1e-12 below the clamp), times the offset.
          T gn[3];
          render::kernels::unit_vector_backward(f.n, g, d[v], static_cast<T>(kMinNormal), gn);
          T g1[3], g2[3];
          render::kernels::cross3(f.e2, gn, g1);  // dL/de1
          render::kernels::cross3(gn, f.e1, g2);  // dL/de2
          T* qa = gb + c[0] * 3;
          T* qb = gb + c[1] * 3;
          T* qc = gb + c[2] * 3;
          for (int k = 0; k < 3; ++k) {
            qb[k] += g1[k];
            qc[k] += g2[k];
            qa[k] -= g1[k] + g2[k];
          }
        }
      }
    });
  });
  return grad_body;
}

}  // namespace kernels

namespace {

using torch::autograd::AutogradContext;
using torch::autograd::tensor_list;

class ApplyBindingFunction : public torch::autograd::Function<ApplyBindingFunction> {
 public:
  static torch::Tensor forward(AutogradContext* ctx, const torch::Tensor& body_vertices, const torch::Tensor& corners,
                               const torch::Tensor& gamma, const torch::Tensor& offset) {
    ctx->save_for_backward({body_vertices, corners, gamma, offset});
    return kernels::apply_binding_forward_cpu(body_vertices, corners, gamma, offset);
  }

  static tensor_list backward(AutogradContext* ctx, tensor_list grad_outputs) {
    const auto s = ctx->get_saved_variables();
    return {kernels::apply_binding_backward_cpu(grad_outputs[0].contiguous(), s[0], s[1], s[2], s[3]), torch::Tensor(),
            torch::Tensor(), torch::Tensor()};
  }
};

}  // namespace

BindingTensors binding_tensors(const Binding& binding, const MatX3i& body_faces, torch::ScalarType dtype) {
  const int64_t V = static_cast<int64_t>(binding.face.size());
  if (binding.barycentric.rows() != V || static_cast<int64_t>(binding.offset.size()) != V) {
    fail(ErrorCode::kBadValue, "binding", "", "the binding has {} faces, {} barycentrics and {} offsets", V,
         binding.barycentric.rows(), binding.offset.size());
  }
  BindingTensors t;
  t.corners = torch::empty({V, 3}, torch::kInt64);
  auto c = t.corners.accessor<int64_t, 2>();
  for (int64_t v = 0; v < V; ++v) {
    const int f = binding.face[v];
    if (f < 0 || f >= body_faces.rows()) {
      fail(ErrorCode::kBadValue, "binding", "", "vertex {} is bound to face {}, the body has {}", v, f, body_faces.rows());
    }
    for (int k = 0; k < 3; ++k) c[v][k] = body_faces(f, k);
  }
  t.gamma = torch::from_blob(const_cast<float*>(binding.barycentric.data()), {V, 3}, torch::kFloat32).to(dtype, false, true);
  t.offset = torch::from_blob(const_cast<float*>(binding.offset.data()), {V}, torch::kFloat32).to(dtype, false, true);
  return t;
}

torch::Tensor apply_binding(const BindingTensors& binding, const torch::Tensor& body_vertices) {
  if (body_vertices.dim() != 3 || body_vertices.size(2) != 3 || !body_vertices.is_floating_point()) {
    fail(ErrorCode::kBadValue, "binding", "", "body vertices must be (B,V,3) float32 or float64, not {}",
         c10::str(body_vertices.sizes()));
  }
  if (body_vertices.is_cuda()) fail(ErrorCode::kUnsupported, "binding", "", "this build has no CUDA kernel for the binding");
  if (binding.corners.numel() > 0 && binding.corners.max().item<int64_t>() >= body_vertices.size(1)) {
    fail(ErrorCode::kBadValue, "binding", "", "the binding's faces index past the body's {} vertices", body_vertices.size(1));
  }
  const torch::ScalarType dtype = body_vertices.scalar_type();
  return ApplyBindingFunction::apply(body_vertices.contiguous(), binding.corners, binding.gamma.to(dtype),
                                     binding.offset.to(dtype));
}

torch::Tensor apply_binding(const Binding& binding, const torch::Tensor& body_vertices, const MatX3i& body_faces) {
  return apply_binding(binding_tensors(binding, body_faces, body_vertices.scalar_type()), body_vertices);
}

MatX3f apply_binding(const Binding& binding, const MatX3f& body_vertices, const MatX3i& body_faces) {
  const torch::Tensor bv =
      torch::from_blob(const_cast<float*>(body_vertices.data()), {1, body_vertices.rows(), 3}, torch::kFloat32).clone();
  const torch::Tensor out = apply_binding(binding, bv, body_faces)[0].contiguous();
  return Eigen::Map<const MatX3f>(out.data_ptr<float>(), out.size(0), 3);
}

}  // namespace atu::fit
