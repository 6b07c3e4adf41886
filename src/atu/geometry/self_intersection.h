// Counts pairs of faces that cross each other (faces sharing a vertex excluded): the check
// that a body model's rest pose, or a deformed mesh, does not pass through itself. Uniform
// grid over face bounds, then edge-against-triangle tests both ways.
#pragma once

#include <utility>
#include <vector>

#include "atu/geometry/triangle_mesh.h"

namespace atu::geometry {

// Stops counting at max_pairs (0: no limit). pairs, when given, receives the face pairs.
int64_t count_self_intersections(const MatX3f& vertices, const MatX3i& faces, int64_t max_pairs = 0,
                                 std::vector<std::pair<int, int>>* pairs = nullptr);

}  // namespace atu::geometry
