// `atu register MESH --model SPEC -o DIR`: registration at t = 0 and the binding of the mesh
// to the fitted body (the paper's "SMPL Registration" and "SMPL as a Deformation Proxy").
#include "atu/body/model_spec.h"
#include "atu/body/pose_prior.h"
#include "atu/cli/command.h"
#include "atu/core/log.h"
#include "atu/pipeline/input_mesh.h"
#include "atu/pipeline/registration_stage.h"

namespace atu::cli {

void add_register_command(CLI::App& app, Commands& commands) {
  struct Options {
    std::string mesh, model = "default", output, prior, up = "auto", landmark_model = "full";
    fit::RegistrationOptions registration;
    int views = 16;
  };
  auto o = std::make_shared<Options>();
  CLI::App* sub = app.add_subcommand(
      "register", "Fit a body model to a humanoid mesh (3D BlazePose joints from 16 renders, then joints + surface) and "
                  "bind the mesh to it");
  sub->add_option("mesh", o->mesh, "Humanoid mesh (any format atu render reads)")->required();
  sub->add_option("--model", o->model, "Body model spec")->capture_default_str();
  sub->add_option("--prior", o->prior, "Pose prior .npz whose latent is optimised (atu prior train or VPoser v2); default: the one setup.sh installs for the default body; none: without");
  sub->add_option("--up", o->up, "Up axis of the file (auto, x, y, z, ...)")->capture_default_str();
  sub->add_option("--views", o->views, "Views rendered for the landmarks")->check(CLI::Range(4, 64))->capture_default_str();
  sub->add_option("--landmark-model", o->landmark_model, "BlazePose lite, full or heavy")->capture_default_str();
  sub->add_option("--seed", o->registration.seed, "Random seed (surface samples)")->capture_default_str();
  sub->add_option("-o,--output", o->output, "Output folder")->required();
  commands.push_back({sub, [o] {
    const pipeline::InputMesh input = pipeline::load_input_mesh(o->mesh, geometry::parse_up_axis(o->up));
    const body::BodyModel model(body::load_body_model(o->model));
    const std::unique_ptr<body::PosePrior> prior = load_prior_option(o->prior, o->model);
    vision::BlazePoseOptions pose_options;
    pose_options.model = o->landmark_model;
    vision::BlazePose pose(pose_options);
    pipeline::RegistrationStageOptions options;
    options.registration = o->registration;
    options.views.views = o->views;
    const pipeline::RegisteredMesh registered = pipeline::register_input_mesh(input, model, pose, prior.get(), options);
    pipeline::write_registration(o->output, input, model, registered);
    spdlog::info("wrote {} (registration.json/.npz, binding.npz, body.ply, overlay.png)", o->output);
  }});
}

}  // namespace atu::cli
