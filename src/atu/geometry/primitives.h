// Closed primitive meshes (outward, counter-clockwise) for tests, benchmarks and as building
// blocks of procedural geometry.
#pragma once

#include "atu/geometry/triangle_mesh.h"

namespace atu::geometry {

// Axis-aligned box centred at centre with the given full sizes; 8 vertices, 12 faces.
TriangleMesh make_box(const Eigen::Vector3f& centre, const Eigen::Vector3f& size);

// Latitude-longitude sphere: rings >= 2, segments >= 3; 2 + (rings-1)*segments vertices.
TriangleMesh make_uv_sphere(const Eigen::Vector3f& centre, float radius, int rings, int segments);

// Concatenates meshes (faces re-indexed).
TriangleMesh concatenate(const TriangleMesh& a, const TriangleMesh& b);

}  // namespace atu::geometry
