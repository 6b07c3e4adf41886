// `atu register MESH --model SPEC -o DIR`: registration at t = 0 and the binding of the mesh
// to the fitted body (the paper's "SMPL Registration" and "SMPL as a Deformation Proxy").
#include <nlohmann/json.hpp>

#include "atu/body/model_spec.h"
#include "atu/body/pose_prior.h"
#include "atu/cli/command.h"
#include "atu/core/atomic_file.h"
#include "atu/core/error.h"
#include "atu/core/log.h"
#include "atu/fit/binding.h"
#include "atu/fit/registration.h"
#include "atu/io/image_io.h"
#include "atu/io/mesh_export.h"
#include "atu/io/npy.h"
#include "atu/pipeline/input_mesh.h"
#include "atu/render/shade.h"

namespace atu::cli {
namespace {

std::vector<float> floats(const torch::Tensor& t) {
  const torch::Tensor c = t.detach().contiguous().to(torch::kFloat32);
  return std::vector<float>(c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
}

// The input shaded grey with the fitted body's silhouette tinted over it.
Image overlay(const MatX3f& input, const MatX3i& input_faces, const MatX3f& body, const MatX3i& body_faces, float azimuth) {
  render::CameraSettings settings;
  settings.width = 384;
  settings.height = 640;
  settings.azimuth_deg = azimuth;
  const render::Camera camera = render::make_camera(input, settings);
  Image image = render::render_shaded(input, input_faces, camera);
  const Image mask = render::render_mask(body, body_faces, camera);
  for (int y = 0; y < image.height; ++y) {
    for (int x = 0; x < image.width; ++x) {
      if (!mask.at(x, y)[0]) continue;
      uint8_t* p = image.at(x, y);
      p[0] = static_cast<uint8_t>(0.5 * p[0] + 0.5 * 230);
      p[1] = static_cast<uint8_t>(0.5 * p[1] + 0.5 * 60);
      p[2] = static_cast<uint8_t>(0.5 * p[2] + 0.5 * 40);
    }
  }
  return image;
}

}  // namespace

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
  sub->add_option("--prior", o->prior, "Pose prior .npz (atu prior train or VPoser v2); optimises its latent");
  sub->add_option("--up", o->up, "Up axis of the file (auto, x, y, z, ...)")->capture_default_str();
  sub->add_option("--views", o->views, "Views rendered for the landmarks")->check(CLI::Range(4, 64))->capture_default_str();
  sub->add_option("--landmark-model", o->landmark_model, "BlazePose lite, full or heavy")->capture_default_str();
  sub->add_option("--seed", o->registration.seed, "Random seed (surface samples)")->capture_default_str();
  sub->add_option("-o,--output", o->output, "Output folder")->required();
  commands.push_back({sub, [o] {
    const pipeline::InputMesh input = pipeline::load_input_mesh(o->mesh, geometry::parse_up_axis(o->up));
    const body::BodyModel model(body::load_body_model(o->model));
    std::unique_ptr<body::PosePrior> prior;
    if (!o->prior.empty()) prior = std::make_unique<body::PosePrior>(body::load_pose_prior(o->prior));
    vision::BlazePoseOptions pose_options;
    pose_options.model = o->landmark_model;
    vision::BlazePose pose(pose_options);
    vision::MultiViewOptions views;
    views.views = o->views;
    const MatX3f& vertices = input.normalized.vertices;
    const vision::MultiViewLandmarks landmarks = vision::triangulate_mesh_landmarks(vertices, input.normalized.faces, pose, views);
    const int seen = landmarks.views_with_person, total = static_cast<int>(landmarks.views.size());
    spdlog::info("landmarks: a person in {} of {} views", seen, total);
    if (2 * seen < total) {
      fail(ErrorCode::kNoResult, "registration", o->mesh, "no humanoid found in {} of {} views", total - seen, total);
    }
    const fit::Registration r = fit::register_body(model, vertices, landmarks, prior.get(), o->registration);
    const fit::Binding binding = fit::bind_mesh(vertices, input.normalized.faces, r.body_vertices, model.data().faces);
    const MatX3f rebuilt = fit::apply_binding(binding, r.body_vertices, model.data().faces);
    const double binding_error = (rebuilt - vertices).cwiseAbs().maxCoeff();

    const std::filesystem::path dir(o->output);
    std::filesystem::create_directories(dir);
    io::NpzArchive npz;
    npz["betas"] = io::make_array({r.betas.size(0)}, floats(r.betas));
    npz["pose"] = io::make_array({r.pose.size(0), 3}, floats(r.pose));
    npz["global_rotation"] = io::make_array({3, 3}, floats(r.global_rotation));
    npz["translation"] = io::make_array({3}, floats(r.translation));
    npz["scale"] = io::make_array({}, std::vector<double>{r.scale});
    npz["joint_names"] = io::make_text_lines(model.data().joint_names);
    npz["model"] = io::make_text(model.data().name);
    io::write_npz(dir / "registration.npz", npz);
    io::NpzArchive bnpz;
    bnpz["face"] = io::make_array({static_cast<int64_t>(binding.face.size())}, std::vector<int32_t>(binding.face.begin(), binding.face.end()));
    bnpz["barycentric"] = io::make_array({binding.barycentric.rows(), 3},
                                         std::vector<float>(binding.barycentric.data(), binding.barycentric.data() + binding.barycentric.size()));
    bnpz["offset"] = io::make_array({static_cast<int64_t>(binding.offset.size())}, binding.offset);
    io::write_npz(dir / "binding.npz", bnpz);
    io::write_mesh(dir / "body.ply", r.body_vertices, model.data().faces);
    const Image front = overlay(vertices, input.normalized.faces, r.body_vertices, model.data().faces, 0);
    const Image side = overlay(vertices, input.normalized.faces, r.body_vertices, model.data().faces, 90);
    Image both(front.width * 2, front.height, 3, 255);
    for (int y = 0; y < front.height; ++y) {
      std::copy_n(front.at(0, y), front.width * 3, both.at(0, y));
      std::copy_n(side.at(0, y), side.width * 3, both.at(front.width, y));
    }
    io::write_image(dir / "overlay.png", both);

    // Joint error of the fitted body against the triangulated joints, in metres of the body.
    double sum = 0, wsum = 0;
    for (int k = 0; k < 24; ++k) {
      const double w = landmarks.joints.confidence[k];
      if (!(w > 0)) continue;
      sum += w * (r.body_joints.row(k).transpose().cast<double>() - landmarks.joints.position[k]).norm();
      wsum += w;
    }
    const double metres = 1.0 / r.scale;  // normalised units per metre of the model is r.scale
    nlohmann::json stages = nlohmann::json::array();
    for (const auto& s : r.stages) {
      nlohmann::json terms = nlohmann::json::object();
      for (const auto& [name, value] : s.terms) terms[name] = value;
      stages.push_back({{"stage", s.name}, {"iterations", s.iterations}, {"terms", terms}});
    }
    const nlohmann::json out = {
        {"mesh", o->mesh},
        {"model", model.data().name},
        {"views_with_person", seen},
        {"views", total},
        {"scale", r.scale},
        {"betas", floats(r.betas)},
        {"joint_error_vs_triangulated_m", wsum > 0 ? sum / wsum * metres : 0.0},
        {"landmark_error_m", r.landmark_error * metres},
        {"surface_error_m", r.surface_error * metres},
        {"binding",
         {{"filtered_distance", binding.filtered_distance},
          {"filtered_normal", binding.filtered_normal},
          {"filtered_neighbourhood", binding.filtered_neighbourhood},
          {"rebound", binding.rebound},
          {"max_reconstruction_error", binding_error}}},
        {"stages", stages}};
    write_file_atomic(dir / "registration.json", out.dump(2) + "\n", "registration");
    spdlog::info("registered {} with {}: joints {:.1f} mm from the triangulated ones, surface {:.1f} mm (in the body's "
                 "metres); wrote {}",
                 o->mesh, model.data().name, 1000 * out["joint_error_vs_triangulated_m"].get<double>(),
                 1000 * r.surface_error * metres, dir.string());
  }});
}

}  // namespace atu::cli
