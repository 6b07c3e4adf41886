// The user's mesh as every stage sees it: imported, cleaned, and placed in atu's normalised
// frame (unit height, centred, +Y up, facing +Z), with the transform back to the file's frame.
#pragma once

#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "atu/geometry/clean_mesh.h"
#include "atu/geometry/normalize.h"
#include "atu/geometry/triangle_mesh.h"

namespace atu::pipeline {

struct InputMesh {
  std::filesystem::path path;
  std::string format;               // importer name
  int source_meshes = 0;            // sub-meshes merged on import
  geometry::TriangleMesh mesh;      // cleaned, in the file's units and axes
  geometry::TriangleMesh normalized;  // the same vertices in atu's frame
  geometry::Normalization normalization;
  geometry::CleanReport clean;
};

// Throws atu::Error naming the file for anything import_mesh rejects, and for meshes that
// are empty after clean-up.
InputMesh load_input_mesh(const std::filesystem::path& path, geometry::UpAxis up = geometry::UpAxis::kAuto);

// What `atu mesh info` prints: counts, bounds, components, watertightness, up axis.
nlohmann::json describe_input_mesh(const InputMesh& input);

}  // namespace atu::pipeline
