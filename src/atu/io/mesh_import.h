// Reads any mesh format assimp knows (OBJ, PLY, STL, glTF/GLB, FBX, DAE/ZAE, BLEND, X, ...)
// into one triangle soup: node transforms baked in, sub-meshes merged, polygons triangulated,
// points and lines dropped. Welding and orientation are geometry's job (geometry::clean_mesh).
#pragma once

#include <filesystem>
#include <string>

#include "atu/core/matrix_types.h"

namespace atu::io {

struct RawMesh {
  MatX3f vertices;  // (V,3) float32, file units and axes
  MatX3i faces;     // (F,3) int32
  int source_meshes = 0;     // sub-meshes merged
  int skipped_primitives = 0;  // point and line primitives dropped
  std::string format;        // assimp's name for the importer, e.g. "Wavefront Object Importer"
};

// Throws atu::Error naming the file: kNotFound (missing), kUnsupported (unknown extension),
// kBadFormat (assimp cannot parse it, it has no triangles, or a coordinate is NaN/Inf).
RawMesh import_mesh(const std::filesystem::path& path);

// Extensions import_mesh accepts, as "*.obj;*.ply;..." (assimp's list).
std::string supported_mesh_extensions();

}  // namespace atu::io
