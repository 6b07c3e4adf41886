// Makes a mesh manifold by cutting it along edges that three or more faces share and then
// giving each vertex one copy per fan of faces still connected around it. Where two sheets
// touch (surface nets at a saddle, a scan folding onto itself) they become two sheets with
// coincident vertices; nothing is removed.
#pragma once

#include "atu/geometry/triangle_mesh.h"

namespace atu::geometry {

struct SplitReport {
  int cut_edges = 0;       // edges that had 3 or more faces
  int added_vertices = 0;  // copies made
};

TriangleMesh split_nonmanifold(const TriangleMesh& mesh, SplitReport* report = nullptr);

}  // namespace atu::geometry
