// Makes face orientation consistent within each edge-connected patch (flood fill across
// manifold edges) and then outward (positive signed volume about the patch centroid).
// Scans and exported assets often mix orientations, which breaks normals, shading and the
// binding's signed offsets.
#pragma once

#include "atu/geometry/triangle_mesh.h"

namespace atu::geometry {

struct OrientReport {
  int flipped_for_consistency = 0;  // faces flipped to agree with their patch
  int flipped_outward = 0;          // faces flipped because their patch faced inward
  int patches = 0;
};

// Reorders face vertex indices in place.
OrientReport orient_faces(const MatX3f& vertices, MatX3i& faces);

}  // namespace atu::geometry
