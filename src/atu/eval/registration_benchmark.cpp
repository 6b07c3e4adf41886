#include "atu/eval/registration_benchmark.h"

#include <cmath>
#include <random>

#include <fmt/format.h>

#include "atu/body/retarget.h"
#include "atu/core/error.h"
#include "atu/core/log.h"
#include "atu/fit/binding.h"
#include "atu/geometry/normalize.h"
#include "atu/geometry/subdivide.h"
#include "atu/io/bvh.h"
#include "atu/vision/multiview_landmarks.h"

namespace atu::eval {

std::string RegistrationBenchmarkResult::summary() const {
  std::string s;
  for (size_t i = 0; i < cases.size(); ++i) {
    const RegistrationCase& c = cases[i];
    s += fmt::format("{} case {}: {} frame {}, yaw {:+.0f} deg, person in {} views: joints {:.1f} mm, vertices {:.1f} mm, "
                     "binding {:.1e}\n",
                     model, i, c.clip, c.clip_frame, c.yaw_deg, c.views_with_person, 1000 * c.joint_error_m,
                     1000 * c.vertex_error_m, c.binding_error);
  }
  s += fmt::format("{}: mean over {} cases: joints {:.1f} mm, vertices {:.1f} mm", model, cases.size(),
                   1000 * mean_joint_error_m, 1000 * mean_vertex_error_m);
  return s;
}

RegistrationBenchmarkResult benchmark_registration(const body::BodyModel& model, vision::BlazePose& pose,
                                                   const RegistrationBenchmarkOptions& options) {
  if (options.clips.empty()) fail(ErrorCode::kBadValue, "bench register", "", "no mocap clips to draw poses from");
  std::vector<body::BodyMotion> motions;
  std::vector<std::string> names;
  for (const auto& clip : options.clips) {
    motions.push_back(body::retarget_bvh(io::read_bvh(clip), model.data(), {10.0, 0.0, -1.0}));
    names.push_back(clip.filename().string());
  }
  std::mt19937 rng(static_cast<uint32_t>(options.seed));
  std::normal_distribution<float> normal(0.0f, 1.0f);
  std::uniform_real_distribution<float> uniform(-1.0f, 1.0f);
  RegistrationBenchmarkResult result;
  result.model = model.data().name;
  torch::NoGradGuard no_grad;
  for (int c = 0; c < options.cases; ++c) {
    RegistrationCase rc;
    const size_t m = static_cast<size_t>(c) % motions.size();
    rc.clip = names[m];
    rc.clip_frame = static_cast<int>(std::uniform_int_distribution<int>(0, motions[m].num_frames() - 1)(rng));
    rc.yaw_deg = options.max_yaw_deg * uniform(rng);
    torch::Tensor betas = torch::zeros({1, model.num_shapes()});
    for (int s = 0; s < model.num_shapes(); ++s) betas[0][s] = std::clamp(normal(rng), -1.5f, 1.5f);
    const float yaw = rc.yaw_deg * static_cast<float>(M_PI) / 180.0f;
    const torch::Tensor R = torch::tensor({std::cos(yaw), 0.0f, std::sin(yaw), 0.0f, 1.0f, 0.0f, -std::sin(yaw), 0.0f,
                                           std::cos(yaw)}).view({1, 3, 3});
    const body::BodyOutput truth = model.forward(betas, motions[m].pose.slice(0, rc.clip_frame, rc.clip_frame + 1), R);
    const torch::Tensor tv = truth.vertices[0].contiguous();
    const MatX3f truth_vertices = Eigen::Map<const MatX3f>(tv.data_ptr<float>(), model.num_vertices(), 3);
    geometry::TriangleMesh mesh;
    mesh.vertices = truth_vertices;
    mesh.faces = model.data().faces;
    mesh = geometry::subdivide_midpoint(mesh);
    for (Eigen::Index v = 0; v < mesh.vertices.rows(); ++v) {
      for (int a = 0; a < 3; ++a) mesh.vertices(v, a) += options.noise_m * normal(rng);
    }
    const geometry::Normalization norm = geometry::compute_normalization(mesh, geometry::UpAxis::kPosY);
    const MatX3f input = norm.apply(mesh.vertices);
    const vision::MultiViewLandmarks landmarks = vision::triangulate_mesh_landmarks(input, mesh.faces, pose);
    rc.views_with_person = landmarks.views_with_person;
    torch::AutoGradMode grad(true);
    const fit::Registration r = fit::register_body(model, input, landmarks, options.prior, options.registration);
    const torch::Tensor gj = model.smpl_joints(truth)[0].contiguous();
    const MatX3f gt_joints = norm.apply(Eigen::Map<const MatX3f>(gj.data_ptr<float>(), 24, 3));
    rc.joint_error_m = (r.body_joints - gt_joints).rowwise().norm().mean() / norm.scale;
    rc.vertex_error_m = (r.body_vertices - norm.apply(truth_vertices)).rowwise().norm().mean() / norm.scale;
    const fit::Binding binding = fit::bind_mesh(input, mesh.faces, r.body_vertices, model.data().faces);
    rc.binding_error = (fit::apply_binding(binding, r.body_vertices, model.data().faces) - input).cwiseAbs().maxCoeff();
    spdlog::info("case {}: joints {:.1f} mm, vertices {:.1f} mm", c, 1000 * rc.joint_error_m, 1000 * rc.vertex_error_m);
    result.mean_joint_error_m += rc.joint_error_m / options.cases;
    result.mean_vertex_error_m += rc.vertex_error_m / options.cases;
    result.cases.push_back(rc);
  }
  return result;
}

}  // namespace atu::eval
