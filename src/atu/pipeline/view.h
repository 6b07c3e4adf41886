// A view a user can carry between commands: the camera and the normalisation of the mesh it
// was set up for. `atu render --camera-out` writes one, `--camera` reads it back so a
// sequence of meshes renders in one fixed frame, and every work directory keeps the one it used.
#pragma once

#include <filesystem>
#include <optional>

#include <nlohmann/json.hpp>

#include "atu/geometry/normalize.h"
#include "atu/render/camera.h"

namespace atu::pipeline {

struct View {
  render::Camera camera;
  std::optional<geometry::Normalization> normalization;  // absent: vertices are already normalised
};

using render::CameraSettings;
using render::make_camera;

nlohmann::json view_to_json(const View& view);
View view_from_json(const nlohmann::json& json, const std::string& source);

void write_view(const std::filesystem::path& path, const View& view);
// Throws atu::Error naming the file and the missing/invalid field.
View read_view(const std::filesystem::path& path);

}  // namespace atu::pipeline
