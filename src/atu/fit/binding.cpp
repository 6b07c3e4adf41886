#include "atu/fit/binding.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <deque>

#include "atu/core/error.h"
#include "atu/core/log.h"
#include "atu/geometry/closest_point.h"
#include "atu/geometry/triangle_mesh.h"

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

torch::Tensor apply_binding(const Binding& binding, const torch::Tensor& body_vertices, const MatX3i& body_faces) {
  const int64_t V = static_cast<int64_t>(binding.face.size());
  std::vector<int64_t> corner(static_cast<size_t>(V) * 3);
  for (int64_t v = 0; v < V; ++v) {
    for (int k = 0; k < 3; ++k) corner[v * 3 + k] = body_faces(binding.face[v], k);
  }
  const torch::Tensor idx = torch::tensor(corner, torch::kInt64);
  const torch::Tensor tri = body_vertices.index_select(1, idx).view({body_vertices.size(0), V, 3, 3});  // (B,V,corner,xyz)
  const torch::Tensor gamma =
      torch::from_blob(const_cast<float*>(binding.barycentric.data()), {V, 3}, torch::kFloat32).clone().to(body_vertices.options());
  const torch::Tensor offset = torch::from_blob(const_cast<float*>(binding.offset.data()), {V}, torch::kFloat32).clone().to(body_vertices.options());
  const torch::Tensor a = tri.select(2, 0), b = tri.select(2, 1), c = tri.select(2, 2);
  const torch::Tensor n = torch::cross(b - a, c - a, -1);
  const torch::Tensor unit = n / n.norm(2, -1, true).clamp_min(1e-12);
  return (tri * gamma.view({1, V, 3, 1})).sum(2) + unit * offset.view({1, V, 1});
}

MatX3f apply_binding(const Binding& binding, const MatX3f& body_vertices, const MatX3i& body_faces) {
  const torch::Tensor bv =
      torch::from_blob(const_cast<float*>(body_vertices.data()), {1, body_vertices.rows(), 3}, torch::kFloat32).clone();
  const torch::Tensor out = apply_binding(binding, bv, body_faces)[0].contiguous();
  return Eigen::Map<const MatX3f>(out.data_ptr<float>(), out.size(0), 3);
}

}  // namespace atu::fit
