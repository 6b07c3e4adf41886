// Drops faces that carry no surface: repeated vertex indices, zero area, and exact
// duplicates of an earlier face (same three vertices in any order).
#pragma once

#include "atu/geometry/triangle_mesh.h"

namespace atu::geometry {

struct DegenerateFaceReport {
  int repeated_index = 0;
  int zero_area = 0;
  int duplicate = 0;
  int total() const { return repeated_index + zero_area + duplicate; }
};

// min_area: faces with area <= min_area are dropped. Returns the kept faces.
MatX3i remove_degenerate_faces(const MatX3f& vertices, const MatX3i& faces, float min_area,
                               DegenerateFaceReport* report = nullptr);

// Drops vertices no face references; new_from_old gets -1 for dropped ones.
TriangleMesh remove_unreferenced_vertices(const TriangleMesh& mesh, Eigen::VectorXi* new_from_old = nullptr);

}  // namespace atu::geometry
