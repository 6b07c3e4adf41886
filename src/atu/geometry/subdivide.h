// Midpoint subdivision: every triangle split in four at its edge midpoints (shared between
// neighbours). The surface is unchanged and the topology is new, which is what a remeshed
// copy of a body needs in registration benchmarks.
#pragma once

#include "atu/geometry/triangle_mesh.h"

namespace atu::geometry {

TriangleMesh subdivide_midpoint(const TriangleMesh& mesh);

}  // namespace atu::geometry
