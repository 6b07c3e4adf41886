#include "atu/geometry/surface_nets.h"

#include <vector>

#include "atu/core/parallel.h"

namespace atu::geometry {

TriangleMesh surface_nets(const std::vector<float>& values, const Grid3& g) {
  const int nx = g.nx, ny = g.ny, nz = g.nz;
  auto at = [&](int i, int j, int k) { return values[(static_cast<size_t>(k) * ny + j) * nx + i]; };
  auto cell_index = [&](int i, int j, int k) { return (static_cast<size_t>(k) * (ny - 1) + j) * (nx - 1) + i; };

  // One vertex per crossed cell, at the mean of the crossings on its 12 edges.
  std::vector<int> cell_vertex(static_cast<size_t>(nx - 1) * (ny - 1) * (nz - 1), -1);
  std::vector<Eigen::Vector3f> positions;
  static const int kCorner[8][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}, {0, 0, 1}, {1, 0, 1}, {0, 1, 1}, {1, 1, 1}};
  static const int kEdge[12][2] = {{0, 1}, {2, 3}, {4, 5}, {6, 7}, {0, 2}, {1, 3}, {4, 6}, {5, 7}, {0, 4}, {1, 5}, {2, 6}, {3, 7}};
  for (int k = 0; k + 1 < nz; ++k) {
    for (int j = 0; j + 1 < ny; ++j) {
      for (int i = 0; i + 1 < nx; ++i) {
        float v[8];
        int inside = 0;
        for (int c = 0; c < 8; ++c) {
          v[c] = at(i + kCorner[c][0], j + kCorner[c][1], k + kCorner[c][2]);
          inside += v[c] < 0;
        }
        if (inside == 0 || inside == 8) continue;
        Eigen::Vector3f sum = Eigen::Vector3f::Zero();
        int crossings = 0;
        for (const auto& e : kEdge) {
          const float a = v[e[0]], b = v[e[1]];
          if ((a < 0) == (b < 0)) continue;
          const float t = a / (a - b);
          const Eigen::Vector3f pa(kCorner[e[0]][0], kCorner[e[0]][1], kCorner[e[0]][2]);
          const Eigen::Vector3f pb(kCorner[e[1]][0], kCorner[e[1]][1], kCorner[e[1]][2]);
          sum += pa + t * (pb - pa);
          ++crossings;
        }
        cell_vertex[cell_index(i, j, k)] = static_cast<int>(positions.size());
        positions.push_back(g.origin + g.cell * (Eigen::Vector3f(i, j, k) + sum / crossings));
      }
    }
  }

  // One quad per crossed edge, joining the four cells around it; counter-clockwise about the
  // edge's axis when the inside is at the edge's lower end (so the normal points outward).
  std::vector<Eigen::Vector3i> faces;
  auto add_quad = [&](int a, int b, int c, int d, bool flip) {
    if (a < 0 || b < 0 || c < 0 || d < 0) return;
    if (flip) std::swap(b, d);
    // Split along the shorter diagonal for better-shaped triangles.
    if ((positions[a] - positions[c]).squaredNorm() <= (positions[b] - positions[d]).squaredNorm()) {
      faces.emplace_back(a, b, c);
      faces.emplace_back(a, c, d);
    } else {
      faces.emplace_back(a, b, d);
      faces.emplace_back(b, c, d);
    }
  };
  for (int k = 1; k + 1 < nz; ++k) {
    for (int j = 1; j + 1 < ny; ++j) {
      for (int i = 0; i + 1 < nx; ++i) {  // edges along x: cells around vary in (y, z)
        const float a = at(i, j, k), b = at(i + 1, j, k);
        if ((a < 0) == (b < 0)) continue;
        add_quad(cell_vertex[cell_index(i, j - 1, k - 1)], cell_vertex[cell_index(i, j, k - 1)],
                 cell_vertex[cell_index(i, j, k)], cell_vertex[cell_index(i, j - 1, k)], b < 0);
      }
    }
  }
  for (int k = 1; k + 1 < nz; ++k) {
    for (int j = 0; j + 1 < ny; ++j) {
      for (int i = 1; i + 1 < nx; ++i) {  // edges along y: cells around vary in (z, x)
        const float a = at(i, j, k), b = at(i, j + 1, k);
        if ((a < 0) == (b < 0)) continue;
        add_quad(cell_vertex[cell_index(i - 1, j, k - 1)], cell_vertex[cell_index(i - 1, j, k)],
                 cell_vertex[cell_index(i, j, k)], cell_vertex[cell_index(i, j, k - 1)], b < 0);
      }
    }
  }
  for (int k = 0; k + 1 < nz; ++k) {
    for (int j = 1; j + 1 < ny; ++j) {
      for (int i = 1; i + 1 < nx; ++i) {  // edges along z: cells around vary in (x, y)
        const float a = at(i, j, k), b = at(i, j, k + 1);
        if ((a < 0) == (b < 0)) continue;
        add_quad(cell_vertex[cell_index(i - 1, j - 1, k)], cell_vertex[cell_index(i, j - 1, k)],
                 cell_vertex[cell_index(i, j, k)], cell_vertex[cell_index(i - 1, j, k)], b < 0);
      }
    }
  }

  TriangleMesh mesh;
  mesh.vertices.resize(static_cast<Eigen::Index>(positions.size()), 3);
  for (size_t i = 0; i < positions.size(); ++i) mesh.vertices.row(static_cast<Eigen::Index>(i)) = positions[i].transpose();
  mesh.faces.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (size_t f = 0; f < faces.size(); ++f) mesh.faces.row(static_cast<Eigen::Index>(f)) = faces[f].transpose();
  return mesh;
}

TriangleMesh surface_nets(const std::function<float(const Eigen::Vector3f&)>& sdf, const Grid3& g) {
  std::vector<float> values(static_cast<size_t>(g.nx) * g.ny * g.nz);
  parallel_for(0, g.nz, 1, [&](int64_t kb, int64_t ke) {
    for (int64_t k = kb; k < ke; ++k) {
      for (int j = 0; j < g.ny; ++j) {
        for (int i = 0; i < g.nx; ++i) {
          values[(static_cast<size_t>(k) * g.ny + j) * g.nx + i] =
              sdf(g.origin + g.cell * Eigen::Vector3f(static_cast<float>(i), static_cast<float>(j), static_cast<float>(k)));
        }
      }
    }
  });
  return surface_nets(values, g);
}

}  // namespace atu::geometry
