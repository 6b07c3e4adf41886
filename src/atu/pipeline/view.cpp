#include "atu/pipeline/view.h"

#include "atu/core/atomic_file.h"
#include "atu/core/error.h"
#include "atu/geometry/triangle_mesh.h"

namespace atu::pipeline {
namespace {

constexpr const char* kStage = "camera file";

nlohmann::json matrix_json(const Eigen::Matrix3f& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (int r = 0; r < 3; ++r) rows.push_back({m(r, 0), m(r, 1), m(r, 2)});
  return rows;
}

template <typename T>
T field(const nlohmann::json& j, const char* key, const std::string& source) {
  if (!j.contains(key)) fail(ErrorCode::kBadFormat, kStage, source, "missing field '{}'", key);
  try {
    return j.at(key).get<T>();
  } catch (const nlohmann::json::exception& e) {
    fail(ErrorCode::kBadFormat, kStage, source, "field '{}' has the wrong type: {}", key, e.what());
  }
}

Eigen::Matrix3f matrix_field(const nlohmann::json& j, const char* key, const std::string& source) {
  const auto rows = field<std::vector<std::vector<float>>>(j, key, source);
  if (rows.size() != 3 || rows[0].size() != 3 || rows[1].size() != 3 || rows[2].size() != 3) {
    fail(ErrorCode::kBadFormat, kStage, source, "field '{}' must be a 3x3 matrix", key);
  }
  Eigen::Matrix3f m;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) m(r, c) = rows[r][c];
  }
  return m;
}

Eigen::Vector3f vector_field(const nlohmann::json& j, const char* key, const std::string& source) {
  const auto v = field<std::vector<float>>(j, key, source);
  if (v.size() != 3) fail(ErrorCode::kBadFormat, kStage, source, "field '{}' must have 3 numbers", key);
  return {v[0], v[1], v[2]};
}

}  // namespace

nlohmann::json view_to_json(const View& view) {
  const render::Camera& c = view.camera;
  nlohmann::json j = {
      {"format", "atu view 1"},
      {"width", c.width},
      {"height", c.height},
      {"fx", c.fx},
      {"fy", c.fy},
      {"cx", c.cx},
      {"cy", c.cy},
      {"cam_from_world",
       {{"rotation", matrix_json(c.cam_from_world_rotation)},
        {"translation", {c.cam_from_world_translation.x(), c.cam_from_world_translation.y(), c.cam_from_world_translation.z()}}}},
      {"conventions", "camera x right, y down, z forward; pixel centres at i+0.5; world = atu normalised frame"},
  };
  if (view.normalization) {
    const geometry::Normalization& n = *view.normalization;
    j["normalization"] = {{"note", "normalized = scale * rotation * input + offset"},
                          {"scale", n.scale},
                          {"rotation", matrix_json(n.rotation)},
                          {"offset", {n.offset.x(), n.offset.y(), n.offset.z()}},
                          {"up_axis", geometry::up_axis_name(n.up)}};
  }
  return j;
}

View view_from_json(const nlohmann::json& j, const std::string& source) {
  View view;
  render::Camera& c = view.camera;
  c.width = field<int>(j, "width", source);
  c.height = field<int>(j, "height", source);
  c.fx = field<float>(j, "fx", source);
  c.fy = field<float>(j, "fy", source);
  c.cx = field<float>(j, "cx", source);
  c.cy = field<float>(j, "cy", source);
  if (c.width <= 0 || c.height <= 0 || !(c.fx > 0) || !(c.fy > 0)) {
    fail(ErrorCode::kBadValue, kStage, source, "image size and focal lengths must be positive");
  }
  const nlohmann::json pose = field<nlohmann::json>(j, "cam_from_world", source);
  c.cam_from_world_rotation = matrix_field(pose, "rotation", source);
  c.cam_from_world_translation = vector_field(pose, "translation", source);
  if ((c.cam_from_world_rotation * c.cam_from_world_rotation.transpose() - Eigen::Matrix3f::Identity()).norm() > 1e-3f) {
    fail(ErrorCode::kBadValue, kStage, source, "cam_from_world.rotation is not a rotation");
  }
  if (j.contains("normalization")) {
    const nlohmann::json& nj = j.at("normalization");
    geometry::Normalization n;
    n.scale = field<float>(nj, "scale", source);
    n.rotation = matrix_field(nj, "rotation", source);
    n.offset = vector_field(nj, "offset", source);
    if (nj.contains("up_axis")) n.up = geometry::parse_up_axis(nj.at("up_axis").get<std::string>());
    n.up_reason = "from " + source;
    if (!(n.scale > 0)) fail(ErrorCode::kBadValue, kStage, source, "normalization.scale must be positive");
    view.normalization = n;
  }
  return view;
}

void write_view(const std::filesystem::path& path, const View& view) {
  write_file_atomic(path, view_to_json(view).dump(2) + "\n", kStage);
}

View read_view(const std::filesystem::path& path) {
  const std::string text = read_file(path, kStage);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    fail(ErrorCode::kBadFormat, kStage, path.string(), "not valid JSON: {}", e.what());
  }
  return view_from_json(j, path.string());
}

}  // namespace atu::pipeline
