#include <filesystem>

#include "atu/cli/command.h"
#include "atu/core/atomic_file.h"
#include "atu/core/error.h"
#include "atu/core/log.h"
#include "atu/body/default_body.h"
#include "atu/io/image_io.h"
#include "atu/io/mesh_export.h"
#include "atu/pipeline/input_mesh.h"
#include "atu/pipeline/view.h"
#include "atu/render/shade.h"

namespace atu::cli {

void add_demo_command(CLI::App& app, Commands& commands) {
  struct Options {
    std::string output = "atu-demo";
    std::string mesh;  // empty: the built-in default body
  };
  auto o = std::make_shared<Options>();
  CLI::App* sub = app.add_subcommand(
      "demo", "The main job on built-in inputs, offline: today the conditioning render (front and side) of the "
              "built-in default body");
  sub->add_option("-o,--output", o->output, "Work directory")->capture_default_str();
  sub->add_option("--mesh", o->mesh, "Input mesh (default: the built-in default body)");
  commands.push_back({sub, [o] {
    const std::filesystem::path dir(o->output);
    ensure_directory(dir, "demo");
    std::filesystem::path mesh = o->mesh;
    if (mesh.empty()) {
      const body::BodyModelData model = body::default_body();
      mesh = dir / "default_body.ply";
      io::write_mesh(mesh, model.template_vertices, model.faces);
    }
    const pipeline::InputMesh input = pipeline::load_input_mesh(mesh);
    write_file_atomic(dir / "mesh_info.json", pipeline::describe_input_mesh(input).dump(2) + "\n", "demo");
    pipeline::CameraSettings settings;
    pipeline::View front{pipeline::make_camera(input.normalized.vertices, settings), input.normalization};
    io::write_image(dir / "first_frame.png", render::render_shaded(input.normalized.vertices, input.normalized.faces, front.camera));
    pipeline::write_view(dir / "camera.json", front);
    settings.azimuth_deg = 90;
    const render::Camera side = pipeline::make_camera(input.normalized.vertices, settings);
    io::write_image(dir / "side.png", render::render_shaded(input.normalized.vertices, input.normalized.faces, side));
    spdlog::info("demo outputs in {}: first_frame.png, side.png, camera.json, mesh_info.json", dir.string());
  }});
}

}  // namespace atu::cli
