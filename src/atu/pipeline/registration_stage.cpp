#include "atu/pipeline/registration_stage.h"

#include "atu/body/rotation.h"
#include "atu/core/atomic_file.h"
#include "atu/core/error.h"
#include "atu/core/log.h"
#include "atu/geometry/figures.h"
#include "atu/io/image_io.h"
#include "atu/io/mesh_export.h"
#include "atu/io/npy.h"
#include "atu/pipeline/npz_tensor.h"
#include "atu/render/shade.h"

namespace atu::pipeline {
namespace {

constexpr const char* kStage = "registration";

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

RegisteredMesh register_input_mesh(const InputMesh& input, const body::BodyModel& model, vision::BlazePose& pose,
                                   const body::PosePrior* prior, const RegistrationStageOptions& options) {
  const MatX3f& vertices = input.normalized.vertices;
  const MatX3i& faces = input.normalized.faces;
  const std::vector<geometry::Figure> figures = geometry::separate_figures(vertices, faces);
  if (figures.size() > 1) {
    std::string sizes;
    for (const auto& f : figures) sizes += fmt::format("{}{} vertices", sizes.empty() ? "" : ", ", f.vertices.size());
    fail(ErrorCode::kNoResult, kStage, input.path.string(),
         "the mesh holds {} separate figures ({}); atu animates one humanoid: split the file into one mesh per "
         "figure (e.g. Blender's Separate > By Loose Parts) and register each",
         figures.size(), sizes);
  }
  RegisteredMesh out;
  out.landmarks = vision::triangulate_mesh_landmarks(vertices, faces, pose, options.views);
  const int seen = out.landmarks.views_with_person, total = static_cast<int>(out.landmarks.views.size());
  spdlog::info("landmarks: a person in {} of {} views; left and right swapped in {}", seen, total,
               out.landmarks.views_swapped);
  if (2 * seen < total) {
    fail(ErrorCode::kNoResult, kStage, input.path.string(), "no humanoid found in {} of {} views", total - seen, total);
  }
  out.registration = fit::register_body(model, vertices, out.landmarks, prior, options.registration);
  const fit::Registration& r = out.registration;
  out.binding = fit::bind_mesh(vertices, faces, r.body_vertices, model.data().faces, options.binding);
  out.binding_error = (fit::apply_binding(out.binding, r.body_vertices, model.data().faces) - vertices).cwiseAbs().maxCoeff();

  // Joint error of the fitted body against the triangulated joints, in metres of the body.
  const double metres = 1.0 / r.scale;  // the model is in metres; normalised = scale * model
  double sum = 0, wsum = 0;
  for (int k = 0; k < 24; ++k) {
    const double w = out.landmarks.joints.confidence[k];
    if (!(w > 0)) continue;
    sum += w * (r.body_joints.row(k).transpose().cast<double>() - out.landmarks.joints.position[k]).norm();
    wsum += w;
  }
  nlohmann::json landmark_table = nlohmann::json::array();
  for (int k = 0; k < 33; ++k) {
    const vision::TriangulatedPoint& p = out.landmarks.landmarks[k];
    nlohmann::json row = {{"index", k}, {"valid", p.valid}, {"confidence", p.confidence}, {"inlier_views", p.inliers}};
    if (p.valid) {
      row["position"] = {p.position.x(), p.position.y(), p.position.z()};
      row["fitted_error_m"] = (r.body_landmarks.row(k).transpose().cast<double>() - p.position).norm() * metres;
    }
    landmark_table.push_back(row);
  }
  nlohmann::json stages = nlohmann::json::array();
  for (const auto& s : r.stages) {
    nlohmann::json terms = nlohmann::json::object();
    for (const auto& [name, value] : s.terms) terms[name] = value;
    stages.push_back({{"stage", s.name}, {"iterations", s.iterations}, {"terms", terms}});
  }
  out.report = {{"mesh", input.path.string()},
                {"model", model.data().name},
                {"prior", prior != nullptr},
                {"views_with_person", seen},
                {"views", total},
                {"views_left_right_swapped", out.landmarks.views_swapped},
                {"scale", r.scale},
                {"betas", float_values(r.betas)},
                {"joint_error_vs_triangulated_m", wsum > 0 ? sum / wsum * metres : 0.0},
                {"landmark_error_m", r.landmark_error * metres},
                {"surface_error_m", r.surface_error * metres},
                {"binding",
                 {{"vertices", vertices.rows()},
                  {"filtered_distance", out.binding.filtered_distance},
                  {"filtered_normal", out.binding.filtered_normal},
                  {"filtered_neighbourhood", out.binding.filtered_neighbourhood},
                  {"rebound", out.binding.rebound},
                  {"max_reconstruction_error", out.binding_error}}},
                {"stages", stages},
                {"landmarks", landmark_table}};
  spdlog::info("registered {} with {}: joints {:.1f} mm from the triangulated ones, surface {:.1f} mm (in the body's "
               "metres)",
               input.path.filename().string(), model.data().name,
               1000 * out.report["joint_error_vs_triangulated_m"].get<double>(), 1000 * r.surface_error * metres);
  return out;
}

void write_registration(const std::filesystem::path& dir, const InputMesh& input, const body::BodyModel& model,
                        const RegisteredMesh& registered) {
  const fit::Registration& r = registered.registration;
  const fit::Binding& binding = registered.binding;
  std::filesystem::create_directories(dir);
  io::NpzArchive npz;
  npz["betas"] = io::make_array({r.betas.size(0)}, float_values(r.betas));
  npz["pose"] = io::make_array({r.pose.size(0), 3}, float_values(r.pose));
  npz["global_rotation"] = io::make_array({3, 3}, float_values(r.global_rotation));
  npz["translation"] = io::make_array({3}, float_values(r.translation));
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
  const MatX3f& vertices = input.normalized.vertices;
  const Image front = overlay(vertices, input.normalized.faces, r.body_vertices, model.data().faces, 0);
  const Image side = overlay(vertices, input.normalized.faces, r.body_vertices, model.data().faces, 90);
  Image both(front.width * 2, front.height, 3, 255);
  for (int y = 0; y < front.height; ++y) {
    std::copy_n(front.at(0, y), front.width * 3, both.at(0, y));
    std::copy_n(side.at(0, y), side.width * 3, both.at(front.width, y));
  }
  io::write_image(dir / "overlay.png", both);
  write_file_atomic(dir / "registration.json", registered.report.dump(2) + "\n", "registration");
}

LoadedRegistration load_registration(const std::filesystem::path& dir, const body::BodyModel& model) {
  const std::filesystem::path rpath = dir / "registration.npz", bpath = dir / "binding.npz";
  const io::NpzArchive npz = io::read_npz(rpath);
  const std::string name = io::require(npz, "model", rpath).text();
  if (name != model.data().name) {
    fail(ErrorCode::kBadValue, kStage, rpath.string(), "registered with body model '{}', but '{}' was given", name,
         model.data().name);
  }
  LoadedRegistration out;
  fit::Registration& r = out.registration;
  r.betas = read_npz_tensor(npz, "betas", rpath, kStage, {{model.num_shapes()}});
  r.pose = read_npz_tensor(npz, "pose", rpath, kStage, {{model.num_joints(), 3}});
  r.global_rotation = read_npz_tensor(npz, "global_rotation", rpath, kStage, {{3, 3}});
  r.translation = read_npz_tensor(npz, "translation", rpath, kStage, {{3}});
  r.scale = read_npz_tensor(npz, "scale", rpath, kStage, std::vector<int64_t>{}).item<double>();
  if (!(r.scale > 0)) fail(ErrorCode::kBadValue, kStage, rpath.string(), "scale {} is not positive", r.scale);
  {
    torch::NoGradGuard no_grad;
    const body::BodyOutput body = model.forward(r.betas.unsqueeze(0), r.pose.unsqueeze(0), r.global_rotation.unsqueeze(0),
                                                r.translation.unsqueeze(0), torch::full({1}, r.scale));
    const torch::Tensor v = body.vertices[0].contiguous(), j = model.smpl_joints(body)[0].contiguous();
    r.body_vertices = Eigen::Map<const MatX3f>(v.data_ptr<float>(), v.size(0), 3);
    r.body_joints = Eigen::Map<const MatX3f>(j.data_ptr<float>(), j.size(0), 3);
  }
  const io::NpzArchive b = io::read_npz(bpath);
  const std::vector<int32_t> face = io::require(b, "face", bpath).values<int32_t>(bpath.string());
  const std::vector<float> gamma = io::require(b, "barycentric", bpath).values<float>(bpath.string());
  const std::vector<float> offset = io::require(b, "offset", bpath).values<float>(bpath.string());
  if (gamma.size() != 3 * face.size() || offset.size() != face.size()) {
    fail(ErrorCode::kBadFormat, kStage, bpath.string(), "face, barycentric and offset disagree on the vertex count");
  }
  const int64_t body_faces = model.data().faces.rows();
  for (int32_t f : face) {
    if (f < 0 || f >= body_faces) fail(ErrorCode::kBadValue, kStage, bpath.string(), "face index {} out of range", f);
  }
  out.binding.face.assign(face.begin(), face.end());
  out.binding.barycentric = Eigen::Map<const MatX3f>(gamma.data(), static_cast<Eigen::Index>(face.size()), 3);
  out.binding.offset = offset;
  return out;
}

}  // namespace atu::pipeline
