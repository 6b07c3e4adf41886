#include "atu/geometry/primitives.h"

#include <cmath>

namespace atu::geometry {

TriangleMesh make_box(const Eigen::Vector3f& centre, const Eigen::Vector3f& size) {
  TriangleMesh m;
  m.vertices.resize(8, 3);
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3f corner((i & 1) ? 0.5f : -0.5f, (i & 2) ? 0.5f : -0.5f, (i & 4) ? 0.5f : -0.5f);
    m.vertices.row(i) = (centre + corner.cwiseProduct(size)).transpose();
  }
  m.faces.resize(12, 3);
  m.faces << 0, 2, 1, 1, 2, 3,  // -z
      4, 5, 6, 5, 7, 6,         // +z
      0, 1, 4, 1, 5, 4,         // -y
      2, 6, 3, 3, 6, 7,         // +y
      0, 4, 2, 2, 4, 6,         // -x
      1, 3, 5, 3, 7, 5;         // +x
  return m;
}

TriangleMesh make_uv_sphere(const Eigen::Vector3f& centre, float radius, int rings, int segments) {
  TriangleMesh m;
  const int nv = 2 + (rings - 1) * segments;
  m.vertices.resize(nv, 3);
  m.vertices.row(0) = (centre + Eigen::Vector3f(0, radius, 0)).transpose();
  for (int r = 1; r < rings; ++r) {
    const float theta = static_cast<float>(M_PI) * r / rings;
    for (int s = 0; s < segments; ++s) {
      const float phi = 2.0f * static_cast<float>(M_PI) * s / segments;
      m.vertices.row(1 + (r - 1) * segments + s) =
          (centre + radius * Eigen::Vector3f(std::sin(theta) * std::sin(phi), std::cos(theta),
                                             std::sin(theta) * std::cos(phi)))
              .transpose();
    }
  }
  m.vertices.row(nv - 1) = (centre - Eigen::Vector3f(0, radius, 0)).transpose();
  const int nf = 2 * segments * (rings - 1);
  m.faces.resize(nf, 3);
  int f = 0;
  auto ring = [&](int r, int s) { return 1 + (r - 1) * segments + ((s % segments) + segments) % segments; };
  for (int s = 0; s < segments; ++s) m.faces.row(f++) << 0, ring(1, s), ring(1, s + 1);
  for (int r = 1; r < rings - 1; ++r) {
    for (int s = 0; s < segments; ++s) {
      m.faces.row(f++) << ring(r, s), ring(r + 1, s), ring(r + 1, s + 1);
      m.faces.row(f++) << ring(r, s), ring(r + 1, s + 1), ring(r, s + 1);
    }
  }
  for (int s = 0; s < segments; ++s) m.faces.row(f++) << nv - 1, ring(rings - 1, s + 1), ring(rings - 1, s);
  return m;
}

TriangleMesh concatenate(const TriangleMesh& a, const TriangleMesh& b) {
  TriangleMesh m;
  m.vertices.resize(a.vertices.rows() + b.vertices.rows(), 3);
  m.vertices << a.vertices, b.vertices;
  m.faces.resize(a.faces.rows() + b.faces.rows(), 3);
  m.faces.topRows(a.faces.rows()) = a.faces;
  m.faces.bottomRows(b.faces.rows()) = b.faces.array() + a.num_vertices();
  return m;
}

}  // namespace atu::geometry
