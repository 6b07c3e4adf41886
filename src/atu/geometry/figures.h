// Separate figures in one mesh: groups of connected components whose bounding boxes touch
// (a body with its eyes, clothes, hair or a held prop is one figure), kept as a figure when
// it is at least half as tall as the tallest group. atu animates one humanoid, so a file
// with two people standing apart must be split before registration, not fitted as one.
#pragma once

#include <vector>

#include "atu/core/matrix_types.h"

namespace atu::geometry {

struct Figure {
  std::vector<int> vertices;  // indices into the mesh's vertices
  float height = 0;           // extent along +Y
};

// vertices (V,3) with +Y up; faces (F,3). Figures sorted by vertex count, largest first;
// smaller groups (a ball on the floor) are not figures.
std::vector<Figure> separate_figures(const MatX3f& vertices, const MatX3i& faces, float min_height_fraction = 0.5f);

}  // namespace atu::geometry
