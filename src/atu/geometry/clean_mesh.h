// The clean-up every imported mesh goes through before anything else sees it: weld
// duplicate vertices, drop degenerate and duplicate faces and unreferenced vertices, make
// orientation consistent and outward. The report says what was changed, for `atu mesh info`.
#pragma once

#include "atu/geometry/triangle_mesh.h"

namespace atu::geometry {

struct CleanOptions {
  float weld_tolerance = 1e-6f;  // relative to the bounding-box diagonal
  bool weld = true;              // false: keep coincident vertices apart (already manifold meshes)
  bool orient = true;
};

struct CleanReport {
  int input_vertices = 0;
  int input_faces = 0;
  int welded_vertices = 0;
  int repeated_index_faces = 0;
  int zero_area_faces = 0;
  int duplicate_faces = 0;
  int unreferenced_vertices = 0;
  int flipped_faces = 0;
};

TriangleMesh clean_mesh(const TriangleMesh& raw, const CleanOptions& options = {},
                        CleanReport* report = nullptr);

}  // namespace atu::geometry
