// Extracts the zero level set of a scalar field sampled on a regular grid as a closed,
// consistently oriented triangle mesh (naive surface nets: one vertex per cell that the
// surface crosses, one quad per crossed grid edge). Used to build the built-in default body
// from a signed distance function. Written by hand: no Debian package offers isosurface
// extraction short of CGAL or OpenVDB, both far larger than these hundred lines.
#pragma once

#include <functional>

#include "atu/geometry/triangle_mesh.h"

namespace atu::geometry {

struct Grid3 {
  Eigen::Vector3f origin = Eigen::Vector3f::Zero();  // position of sample (0,0,0)
  float cell = 1.0f;                                  // spacing
  int nx = 0, ny = 0, nz = 0;                         // samples per axis
};

// values (nx*ny*nz) indexed x fastest: values[(k*ny + j)*nx + i]; negative inside. The
// field must be positive on the grid's border for the mesh to be closed. Faces point
// outward (towards positive values).
TriangleMesh surface_nets(const std::vector<float>& values, const Grid3& grid);

// Samples sdf on the grid (in parallel) and extracts its zero level set.
TriangleMesh surface_nets(const std::function<float(const Eigen::Vector3f&)>& sdf, const Grid3& grid);

}  // namespace atu::geometry
