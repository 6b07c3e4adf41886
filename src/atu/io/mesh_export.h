// Writes triangle meshes as binary PLY or OBJ, atomically. Written by hand because these two
// formats are a few lines each and assimp's exporter needs a whole aiScene round trip.
#pragma once

#include <filesystem>

#include "atu/core/matrix_types.h"

namespace atu::io {

// Format from the extension (.ply or .obj); throws atu::Error (kUnsupported) otherwise.
// normals (V,3) optional (empty matrix for none).
void write_mesh(const std::filesystem::path& path, const MatX3f& vertices, const MatX3i& faces,
                const MatX3f& normals = MatX3f());

}  // namespace atu::io
