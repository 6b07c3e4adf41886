// Merges vertices closer than a tolerance. Importers split vertices along UV and normal
// seams; without welding a closed body looks like many open patches (no watertightness, no
// adjacency for ARAP or binding diffusion).
#pragma once

#include "atu/geometry/triangle_mesh.h"

namespace atu::geometry {

struct WeldResult {
  TriangleMesh mesh;
  Eigen::VectorXi new_from_old;  // (V_old) index of each old vertex in the welded mesh
  int merged = 0;                // V_old - V_new
};

// tolerance: absolute distance below which two vertices are one. Grid hashing, O(V).
// Vertices are visited in order; each joins the first kept vertex within tolerance.
WeldResult weld_vertices(const TriangleMesh& mesh, float tolerance);

}  // namespace atu::geometry
