#include <filesystem>

#include "atu/cli/command.h"
#include "atu/core/error.h"
#include "atu/core/log.h"
#include "atu/io/image_io.h"
#include "atu/pipeline/input_mesh.h"
#include "atu/pipeline/view.h"
#include "atu/render/shade.h"

namespace atu::cli {

void add_render_command(CLI::App& app, Commands& commands) {
  struct Options {
    std::string mesh, output, up = "auto", camera_in, camera_out, mask_out;
    pipeline::CameraSettings camera;
    int supersample = 3;
  };
  auto o = std::make_shared<Options>();
  CLI::App* sub = app.add_subcommand(
      "render",
      "Render a mesh as the paper's conditioning frame: normalised to unit height and centred, light grey "
      "Lambert shading on white, antialiased, perspective camera from the front.");
  sub->add_option("mesh", o->mesh, "Mesh file (OBJ, PLY, STL, glTF/GLB, FBX, DAE/ZAE, BLEND, X, ...)")->required();
  sub->add_option("-o,--output", o->output, "Output image (.png or .jpg)")->required();
  sub->add_option("--width", o->camera.width, "Image width in pixels")->capture_default_str();
  sub->add_option("--height", o->camera.height, "Image height in pixels")->capture_default_str();
  sub->add_option("--azimuth", o->camera.azimuth_deg, "Camera azimuth in degrees (0 front, 90 the mesh's left)")->capture_default_str();
  sub->add_option("--elevation", o->camera.elevation_deg, "Camera elevation in degrees")->capture_default_str();
  sub->add_option("--distance", o->camera.distance, "Camera distance in normalised units (default: frame the mesh)");
  sub->add_option("--fov", o->camera.vertical_fov_deg, "Vertical field of view in degrees")->capture_default_str();
  sub->add_option("--up", o->up, "Up axis of the file: auto, x, y, z, +x, -x, ... (auto prints its choice)")->capture_default_str();
  sub->add_option("--supersample", o->supersample, "Antialiasing samples per pixel along each axis")->check(CLI::Range(1, 8))->capture_default_str();
  sub->add_option("--camera", o->camera_in, "Reuse the camera and normalisation of a view file (--camera-out)");
  sub->add_option("--camera-out", o->camera_out, "Write the camera and normalisation used, as JSON");
  sub->add_option("--mask-out", o->mask_out, "Also write the silhouette mask (.png)");
  commands.push_back({sub, [o] {
    const std::filesystem::path output(o->output);
    if (!io::is_image_path(output) || output.extension() == ".bmp" || output.extension() == ".tga") {
      fail(ErrorCode::kUnsupported, "render", o->output, "output must be .png or .jpg");
    }
    pipeline::View view;
    MatX3f vertices;
    MatX3i faces;
    if (!o->camera_in.empty()) {
      view = pipeline::read_view(o->camera_in);
      const pipeline::InputMesh input = pipeline::load_input_mesh(o->mesh, geometry::parse_up_axis(o->up));
      // A fixed frame for a sequence of meshes: the stored normalisation, not this mesh's own.
      vertices = view.normalization ? view.normalization->apply(input.mesh.vertices) : input.mesh.vertices;
      faces = input.mesh.faces;
    } else {
      const pipeline::InputMesh input = pipeline::load_input_mesh(o->mesh, geometry::parse_up_axis(o->up));
      view.camera = pipeline::make_camera(input.normalized.vertices, o->camera);
      view.normalization = input.normalization;
      vertices = input.normalized.vertices;
      faces = input.normalized.faces;
    }
    render::ShadeOptions shade;
    shade.supersample = o->supersample;
    io::write_image(output, render::render_shaded(vertices, faces, view.camera, shade));
    spdlog::info("wrote {} ({}x{})", o->output, view.camera.width, view.camera.height);
    if (!o->mask_out.empty()) io::write_image(o->mask_out, render::render_mask(vertices, faces, view.camera));
    if (!o->camera_out.empty()) pipeline::write_view(o->camera_out, view);
  }});
}

}  // namespace atu::cli
