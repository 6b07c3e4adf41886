#include "atu/fit/registration.h"

#include <cmath>

#include <Eigen/Geometry>

#include "atu/body/joint_names.h"
#include "atu/body/pose_limits.h"
#include "atu/body/rotation.h"
#include "atu/core/error.h"
#include "atu/core/log.h"
#include "atu/geometry/point_index.h"

namespace atu::fit {
namespace {

constexpr const char* kStage = "registration";
// BlazePose torso landmarks: shoulders and hips.
constexpr int kTorso[] = {11, 12, 23, 24};

torch::Tensor to_tensor(const MatX3f& m) {
  return torch::from_blob(const_cast<float*>(m.data()), {m.rows(), 3}, torch::kFloat32).clone();
}

MatX3f to_matrix(const torch::Tensor& t) {
  const torch::Tensor c = t.detach().contiguous();
  return Eigen::Map<const MatX3f>(c.data_ptr<float>(), c.size(0), 3);
}

}  // namespace

Registration register_body(const body::BodyModel& model, const MatX3f& vertices, const vision::MultiViewLandmarks& landmarks,
                           const body::PosePrior* prior, const RegistrationOptions& o) {
  torch::manual_seed(o.seed);
  const int J = model.num_joints(), S = model.num_shapes();
  // Targets: triangulated landmarks with their confidences (0 where not triangulated).
  std::vector<float> target(33 * 3, 0.0f), weight(33, 0.0f);
  for (int k = 0; k < 33; ++k) {
    const vision::TriangulatedPoint& p = landmarks.landmarks[k];
    if (!p.valid) continue;
    for (int a = 0; a < 3; ++a) target[k * 3 + a] = static_cast<float>(p.position[a]);
    weight[k] = static_cast<float>(p.confidence);
  }
  for (int k : kTorso) {
    if (!landmarks.landmarks[k].valid) {
      fail(ErrorCode::kNoResult, kStage, "", "the torso landmarks (shoulders, hips) were not triangulated ({} of {} views "
           "found a person)", landmarks.views_with_person, landmarks.views.size());
    }
  }
  const torch::Tensor target_t = torch::from_blob(target.data(), {1, 33, 3}).clone();
  torch::Tensor weight_t = torch::from_blob(weight.data(), {1, 33}).clone() * model.blazepose_valid().to(torch::kFloat32).unsqueeze(0);
  weight_t = weight_t / weight_t.sum().clamp_min(1e-9);

  // Initial similarity from the torso (Umeyama), body rest landmarks -> triangulated.
  const torch::Tensor rest_landmarks = model.blazepose_landmarks(model.rest(model.zero_betas(1)))[0];
  Eigen::Matrix<float, 3, 4> from, to;
  for (int i = 0; i < 4; ++i) {
    for (int a = 0; a < 3; ++a) {
      from(a, i) = rest_landmarks[kTorso[i]][a].item<float>();
      to(a, i) = target[kTorso[i] * 3 + a];
    }
  }
  const Eigen::Matrix4f similarity = Eigen::umeyama(from, to, true);
  const float s0 = similarity.block<3, 3>(0, 0).col(0).norm();
  const Eigen::Matrix3f R0 = similarity.block<3, 3>(0, 0) / s0;
  const Eigen::AngleAxisf aa0(R0);

  torch::Tensor rotation = torch::tensor({aa0.angle() * aa0.axis().x(), aa0.angle() * aa0.axis().y(),
                                          aa0.angle() * aa0.axis().z()}).view({1, 3}).requires_grad_(true);
  torch::Tensor translation = torch::tensor({similarity(0, 3), similarity(1, 3), similarity(2, 3)}).view({1, 3}).requires_grad_(true);
  torch::Tensor log_scale = torch::full({1}, std::log(s0)).requires_grad_(true);
  torch::Tensor betas = torch::zeros({1, S}).requires_grad_(true);
  torch::Tensor latent = prior ? torch::zeros({1, prior->latent_size()}).requires_grad_(true) : torch::Tensor();
  torch::Tensor body_pose = prior ? torch::Tensor() : torch::zeros({1, J - 1, 3}).requires_grad_(true);
  torch::Tensor prior_joints;
  if (prior) prior_joints = torch::tensor(prior->model_joints(model.data()), torch::kInt64);
  const body::PoseLimits limits = body::make_pose_limits(model.data());
  // The pose lives in the prior's latent while in_latent, else it is free (axis-angle).
  bool in_latent = prior != nullptr;

  const auto full_pose = [&]() {
    if (!in_latent) return torch::cat({torch::zeros({1, 1, 3}), body_pose}, 1);
    const torch::Tensor decoded = prior->decode(latent);  // (1,K,3)
    torch::Tensor pose = torch::zeros({1, J, 3});
    return pose.index_copy(1, prior_joints, decoded);
  };
  const auto pose_prior_term = [&](const torch::Tensor& pose) {
    if (in_latent) return latent.pow(2).sum();
    if (prior) return prior->encode(pose.index_select(1, prior_joints)).first.pow(2).sum();  // the tracker's L_theta
    return body_pose.pow(2).sum();
  };

  // Input surface samples and the reverse-direction index.
  const int n = static_cast<int>(vertices.rows());
  std::vector<int64_t> sample(static_cast<size_t>(std::min(n, o.p2p_samples)));
  {
    const torch::Tensor perm = torch::randperm(n, torch::kInt64);
    for (size_t i = 0; i < sample.size(); ++i) sample[i] = perm[static_cast<int64_t>(i)].item<int64_t>();
  }
  MatX3f samples(static_cast<Eigen::Index>(sample.size()), 3);
  for (size_t i = 0; i < sample.size(); ++i) samples.row(static_cast<Eigen::Index>(i)) = vertices.row(sample[i]);
  const torch::Tensor samples_t = to_tensor(samples);
  const geometry::PointIndex input_index(vertices);

  Registration result;
  struct Stage {
    const char* name;
    int iterations;
    bool pose, shape, surface;
  };
  const Stage stages[] = {{"global", o.global_iterations, false, false, false},
                          {"pose", o.pose_iterations, true, false, false},
                          {"surface", o.surface_iterations, true, true, true}};
  for (const Stage& stage : stages) {
    if (in_latent && stage.surface && o.free_pose_for_surface) {
      // Leave the latent where the landmarks put it: the decoder cannot reproduce every pose
      // (a rest pose far from the mocap it was trained on), the surface fit can.
      torch::NoGradGuard no_grad;
      body_pose = full_pose().slice(1, 1).clone();
      body_pose.requires_grad_(true);
      in_latent = false;
    }
    std::vector<torch::Tensor> params = {rotation, translation, log_scale};
    if (stage.pose) params.push_back(in_latent ? latent : body_pose);
    if (stage.shape) params.push_back(betas);
    torch::optim::Adam adam(params, torch::optim::AdamOptions(o.learning_rate));
    StageReport report;
    report.name = stage.name;
    std::vector<std::pair<std::string, torch::Tensor>> terms;
    double previous = 1e300;
    int stall = 0;
    for (int it = 0; it < stage.iterations; ++it) {
      terms.clear();
      const torch::Tensor pose = full_pose();
      const body::BodyOutput out = model.forward(betas, pose, body::axis_angle_to_matrix(rotation), translation,
                                                 torch::exp(log_scale));
      const torch::Tensor lm = model.blazepose_landmarks(out);
      terms.emplace_back("joints", o.joint_weight * ((lm - target_t).pow(2).sum(2) * weight_t).sum());
      if (stage.pose) {
        terms.emplace_back("pose_prior", o.pose_weight * pose_prior_term(pose));
        terms.emplace_back("bending", o.bending_weight * body::extreme_bending_loss(limits, pose).sum());
        terms.emplace_back("limits", o.limit_weight * body::joint_limit_loss(limits, pose).sum());
      }
      if (stage.shape) terms.emplace_back("shape", o.shape_weight * betas.pow(2).sum());
      if (stage.surface) {
        const MatX3f body_now = to_matrix(out.vertices[0]);
        const geometry::PointIndex body_index(body_now);
        std::vector<int64_t> nearest(sample.size());
        for (size_t i = 0; i < sample.size(); ++i) nearest[i] = body_index.nearest(samples.row(static_cast<Eigen::Index>(i)).transpose());
        const torch::Tensor matched = out.vertices[0].index_select(0, torch::tensor(nearest, torch::kInt64));
        torch::Tensor p2p = (matched - samples_t).pow(2).sum(1).mean();
        // Reverse direction on a subset of body vertices, a tenth of the weight.
        const int64_t stride = std::max<int64_t>(1, body_now.rows() / static_cast<int64_t>(sample.size()));
        std::vector<int64_t> body_ids, input_ids;
        for (int64_t v = 0; v < body_now.rows(); v += stride) {
          body_ids.push_back(v);
          input_ids.push_back(input_index.nearest(body_now.row(v).transpose()));
        }
        MatX3f input_match(static_cast<Eigen::Index>(input_ids.size()), 3);
        for (size_t i = 0; i < input_ids.size(); ++i) input_match.row(static_cast<Eigen::Index>(i)) = vertices.row(input_ids[i]);
        p2p = p2p + 0.1 * (out.vertices[0].index_select(0, torch::tensor(body_ids, torch::kInt64)) - to_tensor(input_match))
                              .pow(2).sum(1).mean();
        terms.emplace_back("p2p", o.p2p_weight * p2p);
      }
      torch::Tensor loss = torch::zeros({});
      for (const auto& t : terms) loss = loss + t.second;
      adam.zero_grad();
      loss.backward();
      adam.step();
      report.iterations = it + 1;
      const double value = loss.item<double>();
      if (!std::isfinite(value)) fail(ErrorCode::kInternal, kStage, "", "the {} stage diverged", stage.name);
      stall = value > previous * (1.0 - 1e-5) ? stall + 1 : 0;
      previous = std::min(previous, value);
      if (stall >= 30) break;  // converged
    }
    for (const auto& t : terms) report.terms.emplace_back(t.first, t.second.item<double>());
    std::string line;
    for (const auto& t : report.terms) line += fmt::format(" {} {:.3e}", t.first, t.second);
    spdlog::info("registration {}: {} iterations;{}", stage.name, report.iterations, line);
    result.stages.push_back(report);
  }

  torch::NoGradGuard no_grad;
  const torch::Tensor pose = full_pose();
  const body::BodyOutput out = model.forward(betas, pose, body::axis_angle_to_matrix(rotation), translation, torch::exp(log_scale));
  result.betas = betas[0].detach().clone();
  result.pose = pose[0].detach().clone();
  result.global_rotation = body::axis_angle_to_matrix(rotation)[0].detach().clone();
  result.translation = translation[0].detach().clone();
  result.scale = std::exp(log_scale.item<double>());
  result.body_vertices = to_matrix(out.vertices[0]);
  result.body_joints = to_matrix(model.smpl_joints(out)[0]);
  const torch::Tensor lm = model.blazepose_landmarks(out);
  result.body_landmarks = to_matrix(lm[0]);
  result.landmark_error = ((lm - target_t).norm(2, 2) * weight_t).sum().item<double>();
  const geometry::PointIndex body_index(result.body_vertices);
  double sum = 0;
  for (Eigen::Index v = 0; v < vertices.rows(); ++v) {
    float d2 = 0;
    body_index.nearest(vertices.row(v).transpose(), &d2);
    sum += std::sqrt(d2);
  }
  result.surface_error = sum / std::max<Eigen::Index>(1, vertices.rows());
  return result;
}

}  // namespace atu::fit
