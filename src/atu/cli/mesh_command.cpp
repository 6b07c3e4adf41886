#include "atu/cli/command.h"
#include "atu/pipeline/input_mesh.h"

namespace atu::cli {

void add_mesh_commands(CLI::App& app, Commands& commands) {
  CLI::App* mesh = app.add_subcommand("mesh", "Inspect meshes");
  mesh->require_subcommand(1);
  struct Options {
    std::string mesh, up = "auto", json;
  };
  auto o = std::make_shared<Options>();
  CLI::App* info = mesh->add_subcommand(
      "info", "Print JSON: vertex/face counts, bounding box, components, watertightness, up axis, clean-up done on import");
  info->add_option("mesh", o->mesh, "Mesh file")->required();
  info->add_option("--up", o->up, "Up axis: auto, x, y, z, +x, -x, ...")->capture_default_str();
  info->add_option("--json", o->json, "Write the JSON to this file instead of stdout");
  commands.push_back({info, [o] {
    const pipeline::InputMesh input = pipeline::load_input_mesh(o->mesh, geometry::parse_up_axis(o->up));
    emit_json(pipeline::describe_input_mesh(input).dump(2), o->json);
  }});
}

}  // namespace atu::cli
