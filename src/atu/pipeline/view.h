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

// How the default camera is placed around a normalised mesh.
struct CameraSettings {
  int width = 768;  // the paper's VDM resolution, portrait
  int height = 1280;
  float azimuth_deg = 0;    // 0 = front
  float elevation_deg = 0;
  float distance = 0;       // <= 0: frame the mesh's bounding box
  float vertical_fov_deg = 35;
};

// The camera for a normalised mesh with the given settings.
render::Camera make_camera(const MatX3f& normalized_vertices, const CameraSettings& settings);

nlohmann::json view_to_json(const View& view);
View view_from_json(const nlohmann::json& json, const std::string& source);

void write_view(const std::filesystem::path& path, const View& view);
// Throws atu::Error naming the file and the missing/invalid field.
View read_view(const std::filesystem::path& path);

}  // namespace atu::pipeline
