#include "atu/pipeline/input_mesh.h"

#include "atu/core/error.h"
#include "atu/core/log.h"
#include "atu/geometry/edge_topology.h"
#include "atu/io/mesh_import.h"

namespace atu::pipeline {

InputMesh load_input_mesh(const std::filesystem::path& path, geometry::UpAxis up) {
  io::RawMesh raw = io::import_mesh(path);
  InputMesh input;
  input.path = path;
  input.format = raw.format;
  input.source_meshes = raw.source_meshes;
  input.mesh = geometry::clean_mesh({std::move(raw.vertices), std::move(raw.faces)}, {}, &input.clean);
  if (input.mesh.num_faces() == 0) {
    fail(ErrorCode::kBadFormat, "mesh import", path.string(), "no faces left after removing {} degenerate ones",
         input.clean.repeated_index_faces + input.clean.zero_area_faces + input.clean.duplicate_faces);
  }
  try {
    input.normalization = geometry::compute_normalization(input.mesh, up);
  } catch (const Error& e) {
    throw Error(e.code(), "mesh normalisation", path.string(), e.message());
  }
  input.normalized.vertices = input.normalization.apply(input.mesh.vertices);
  input.normalized.faces = input.mesh.faces;
  spdlog::info("{}: {} vertices, {} faces; up axis {} ({})", path.filename().string(), input.mesh.num_vertices(),
               input.mesh.num_faces(), geometry::up_axis_name(input.normalization.up), input.normalization.up_reason);
  return input;
}

nlohmann::json describe_input_mesh(const InputMesh& input) {
  const geometry::EdgeTopology topo = geometry::edge_topology(input.mesh.faces);
  const int components = geometry::connected_components(input.mesh.faces, input.mesh.num_vertices());
  const Eigen::AlignedBox3f box = geometry::bounding_box(input.mesh.vertices);
  auto vec = [](const Eigen::Vector3f& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); };
  nlohmann::json rotation = nlohmann::json::array();
  for (int r = 0; r < 3; ++r) rotation.push_back(vec(input.normalization.rotation.row(r).transpose()));
  const geometry::CleanReport& c = input.clean;
  return {
      {"file", input.path.string()},
      {"format", input.format},
      {"vertices", input.mesh.num_vertices()},
      {"faces", input.mesh.num_faces()},
      {"submeshes", input.source_meshes},
      {"bounding_box", {{"min", vec(box.min())}, {"max", vec(box.max())}, {"size", vec(box.sizes())}}},
      {"components", components},
      {"watertight", topo.watertight() && topo.consistently_oriented()},
      {"boundary_edges", topo.boundary_edges},
      {"nonmanifold_edges", topo.nonmanifold_edges},
      {"inconsistently_oriented_edges", topo.inconsistent_edges},
      {"up_axis", geometry::up_axis_name(input.normalization.up)},
      {"up_axis_reason", input.normalization.up_reason},
      {"normalization",
       {{"note", "normalized = scale * rotation * input + offset"},
        {"scale", input.normalization.scale},
        {"rotation", rotation},
        {"offset", vec(input.normalization.offset)}}},
      {"cleanup",
       {{"input_vertices", c.input_vertices},
        {"input_faces", c.input_faces},
        {"welded_vertices", c.welded_vertices},
        {"repeated_index_faces", c.repeated_index_faces},
        {"zero_area_faces", c.zero_area_faces},
        {"duplicate_faces", c.duplicate_faces},
        {"unreferenced_vertices", c.unreferenced_vertices},
        {"flipped_faces", c.flipped_faces}}},
  };
}

}  // namespace atu::pipeline
