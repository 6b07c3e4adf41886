#include "atu/fit/tracker.h"

#include <algorithm>
#include <initializer_list>
#include <cmath>
#include <random>

#include "atu/body/joint_names.h"
#include "atu/body/pose_limits.h"
#include "atu/body/rotation.h"
#include "atu/core/error.h"
#include "atu/core/log.h"
#include "atu/core/progress.h"
#include "atu/fit/landmark_calibration.h"
#include "atu/fit/temporal_filter.h"
#include "atu/fit/tracking_losses.h"
#include "atu/fit/world_landmark_targets.h"
#include "atu/fit/world_angle_targets.h"
#include "atu/render/project.h"
#include "atu/render/shade.h"

namespace atu::fit {
namespace {

constexpr const char* kStage = "tracking";
const char* const kTerms[] = {"joints",     "silhouette", "features", "temporal", "bending",
                              "pose_prior", "arap",       "offsets",  "limits",   "world", "shading",
                              "acceleration", "world_twist", "world_heading", "floor", "still_feet"};
constexpr int kTermCount = 16;
constexpr int64_t kFirstArmPoint = 13, kLeftHip = 23, kRightHip = 24, kFirstLegPoint = 25;  // BlazePose indices
// Mean landmark movement from frame 0 (body heights) at which frame 0's 3D-landmark correction
// has fallen to 1/e: against each landmark's own movement at 0.1 (the previous rule) it took the
// development set from 0.0755 to 0.0746 m MPJPE and the walk's head lean from +0.046 to -0.016 m
// (README, Tracking).
constexpr double kPoseHoldBodyHeights = 0.05;
// The torso twist the twist term allows, degrees: the benchmark's truth reaches 53 (the boxer's
// punches, with the shoulder girdle's own turn in it); a spine's own axial rotation is less.
constexpr double kMaxTorsoTwistDeg = 60;
// Geman-McClure scale of the torso-angle terms beyond their zone, degrees: squared, they
// turned MakeHuman's walk round 150 degrees early where BlazePose swaps its left and right for
// ten frames before the turn (0.0703 -> 0.0870 m MPJPE on the whole clip; README, Tracking).
constexpr double kWorldAngleSigmaDeg = 30;

// The loss log as a (rows, 2 + terms) float64 tensor (iteration, terms, total), for checkpoints.
torch::Tensor log_tensor(const std::vector<TrackingLogEntry>& entries) {
  torch::Tensor log = torch::zeros({static_cast<int64_t>(entries.size()), kTermCount + 2}, torch::kFloat64);
  for (size_t r = 0; r < entries.size(); ++r) {
    log[r][0] = entries[r].iteration;
    for (int k = 0; k < kTermCount; ++k) log[r][1 + k] = entries[r].terms[k].second;
    log[r][1 + kTermCount] = entries[r].total;
  }
  return log;
}

std::vector<TrackingLogEntry> log_entries(const torch::Tensor& log) {
  std::vector<TrackingLogEntry> entries;
  for (int64_t r = 0; r < log.size(0); ++r) {
    TrackingLogEntry e;
    e.iteration = static_cast<int>(log[r][0].item<double>());
    for (int k = 0; k < kTermCount; ++k) e.terms.emplace_back(kTerms[k], log[r][1 + k].item<double>());
    e.total = log[r][1 + kTermCount].item<double>();
    entries.push_back(e);
  }
  return entries;
}

torch::Tensor faces_of(const MatX3i& f) {
  return torch::from_blob(const_cast<int*>(f.data()), {f.rows(), 3}, torch::kInt32).to(torch::kInt64);
}

// Frames of the batch drawn at an iteration: a window of consecutive frames whose start
// depends only on (seed, iteration), so a resumed run draws what an uninterrupted one does.
torch::Tensor batch_frames(int frames, int batch, uint64_t seed, int iteration) {
  const int b = std::min(batch, frames);
  std::mt19937_64 rng(seed * 1000003ULL + static_cast<uint64_t>(iteration));
  const int start = std::uniform_int_distribution<int>(0, frames - b)(rng);
  return torch::arange(start, start + b, torch::kInt64);
}

class Deformer {
 public:
  Deformer(const body::BodyModel& model, const Registration& r, const Binding& binding, Trajectory trajectory,
           torch::Tensor offsets, bool pin_first_frame)
      : model_(model), binding_(binding_tensors(binding, model.data().faces)), trajectory_(std::move(trajectory)),
        offsets_(std::move(offsets)),
        pin_first_frame_(pin_first_frame) {
    betas_ = r.betas.view({1, -1}).to(torch::kFloat32);
    pose0_ = r.pose.to(torch::kFloat32).unsqueeze(0);
    rotation0_ = r.global_rotation.to(torch::kFloat32).unsqueeze(0);
    translation0_ = r.translation.to(torch::kFloat32).view({1, 3});
    scale_ = static_cast<float>(r.scale);
  }
  struct State {
    torch::Tensor pose, rotation, translation;  // (B,J,3), (B,3,3), (B,3)
    body::BodyKeypoints points;                 // joints (B,J,3), smpl (B,24,3), blazepose (B,33,3)
    body::BodyOutput body;                      // with the mesh only
    torch::Tensor mesh;                         // (B,V,3), with the mesh only
  };
  State operator()(const torch::Tensor& frames, bool with_mesh = true) {
    return from_residuals(frames, trajectory_->forward(frames), with_mesh);
  }
  // The state of frames (B) from given trajectory residuals (the trajectory's, filtered).
  // Without the mesh only the keypoints are skinned (BodyModel::keypoints).
  State from_residuals(const torch::Tensor& frames, const TrajectoryOutput& d, bool with_mesh = true) {
    const int64_t B = frames.size(0);
    State s;
    s.pose = pose0_ + d.pose_delta;
    s.rotation = torch::matmul(body::axis_angle_to_matrix(d.rotation_delta), rotation0_);
    s.translation = translation0_ + d.translation_delta;
    if (!with_mesh) {
      s.points = model_.keypoints(betas_.expand({B, -1}), s.pose, s.rotation, s.translation, torch::full({B}, scale_));
      return s;
    }
    s.body = model_.forward(betas_.expand({B, -1}), s.pose, s.rotation, s.translation, torch::full({B}, scale_));
    s.points = model_.keypoints_of(s.body);
    s.mesh = apply_binding(binding_, s.body.vertices);
    if (offsets_.defined()) {
      torch::Tensor delta = offsets_.index_select(0, frames);
      if (pin_first_frame_) delta = delta * (frames != 0).to(delta.scalar_type()).view({B, 1, 1});
      s.mesh = s.mesh + delta;
    }
    return s;
  }
  const torch::Tensor& pose0() const { return pose0_; }

 private:
  const body::BodyModel& model_;
  BindingTensors binding_;
  Trajectory trajectory_;
  torch::Tensor offsets_;
  bool pin_first_frame_ = true;
  torch::Tensor betas_, pose0_, rotation0_, translation0_;
  float scale_ = 1;
};

void check_inputs(const body::BodyModel& model, const Binding& binding, const MatX3f& mesh_vertices,
                  const TrackingObservations& obs) {
  if (!model.blazepose_valid().defined() || !model.smpl_joints_valid().defined()) {
    fail(ErrorCode::kBadValue, kStage, model.data().name, "the body model needs SMPL joint and BlazePose landmark maps");
  }
  if (static_cast<Eigen::Index>(binding.face.size()) != mesh_vertices.rows()) {
    fail(ErrorCode::kBadValue, kStage, "", "the binding has {} vertices, the mesh {}", binding.face.size(),
         mesh_vertices.rows());
  }
  if (!obs.landmarks.defined() || obs.landmarks.dim() != 3 || obs.landmarks.size(1) != 33 || obs.landmarks.size(2) != 3) {
    fail(ErrorCode::kBadValue, kStage, "", "landmarks must be (T,33,3)");
  }
  if (!obs.silhouettes.defined() || obs.silhouettes.dim() != 3 || obs.silhouettes.size(0) != obs.landmarks.size(0)) {
    fail(ErrorCode::kBadValue, kStage, "", "silhouettes must be (T,h,w) with T = {}", obs.landmarks.size(0));
  }
  if (obs.frames() < 1) fail(ErrorCode::kBadValue, kStage, "", "no frames to track");
  const double aspect = static_cast<double>(obs.camera.width) / obs.camera.height;
  const double sil_aspect = static_cast<double>(obs.silhouettes.size(2)) / obs.silhouettes.size(1);
  if (std::abs(aspect / sil_aspect - 1) > 0.02) {
    fail(ErrorCode::kBadValue, kStage, "", "silhouettes are {}x{} but the camera is {}x{}: aspect ratios differ",
         obs.silhouettes.size(2), obs.silhouettes.size(1), obs.camera.width, obs.camera.height);
  }
  if (obs.world_landmarks.defined() && (obs.world_landmarks.sizes() != obs.landmarks.sizes() ||
                                        !torch::isfinite(obs.world_landmarks).all().item<bool>())) {
    fail(ErrorCode::kBadValue, kStage, "", "world landmarks must be finite and (T,33,3) like the landmarks");
  }
  if (obs.intensity.defined() && (obs.intensity.sizes() != obs.silhouettes.sizes() ||
                                  !torch::isfinite(obs.intensity).all().item<bool>())) {
    fail(ErrorCode::kBadValue, kStage, "", "intensity must be finite and (T,h,w) like the silhouettes");
  }
  if (!torch::isfinite(obs.landmarks).all().item<bool>() || !torch::isfinite(obs.silhouettes).all().item<bool>()) {
    fail(ErrorCode::kBadValue, kStage, "", "observations hold NaN or Inf");
  }
}

// Frames [begin, end) of a whole clip's residuals (T rows each).
TrajectoryOutput frames_of(const TrajectoryOutput& r, int64_t begin, int64_t end) {
  return {r.pose_delta.slice(0, begin, end), r.rotation_delta.slice(0, begin, end), r.translation_delta.slice(0, begin, end)};
}

// How a call to fit_trajectory runs beside the options: a start for per-frame parameters,
// and what it hands back besides its result.
struct StageIo {
  const TrajectoryOutput* initial = nullptr;  // per-frame parameters' start (every frame), or none: zero
  const char* progress_label = "tracking";
  TrajectoryOutput* raw = nullptr;            // out: the trajectory's residuals of every frame, before the output filter
  int steps = 0;                              // out: iterations this call ran (stop_after counts these)
};

TrackingResult fit_trajectory(const body::BodyModel& model, const Registration& registration, const Binding& binding,
                              const MatX3f& mesh_vertices, const MatX3i& mesh_faces, const TrackingObservations& obs,
                              const body::PosePrior* prior, const TrackerOptions& o, const FeatureTerm& features,
                              StageIo& io);

}  // namespace

bool loss_window_converged(double previous_mean, double mean, double tolerance) {
  return std::abs(previous_mean - mean) < tolerance * std::abs(previous_mean);
}

bool schedule_lets_fit_stop(int done, int iterations, double learning_rate_end) {
  return learning_rate_end >= 1.0 || 2 * static_cast<int64_t>(done) >= iterations;
}

namespace {

TrackingResult fit_trajectory(const body::BodyModel& model, const Registration& registration, const Binding& binding,
                              const MatX3f& mesh_vertices, const MatX3i& mesh_faces, const TrackingObservations& obs,
                              const body::PosePrior* prior, const TrackerOptions& o, const FeatureTerm& features,
                              StageIo& io) {
  torch::manual_seed(o.seed);
  const int T = obs.frames(), J = model.num_joints();
  TrackingResult result;
  result.frames = T;
  // A new trajectory as these options make it, at the given start.
  const auto make_trajectory = [&] {
    Trajectory t(T, J, o.trajectory);
    if (io.initial) t->set_per_frame(*io.initial);
    return t;
  };
  Trajectory trajectory = make_trajectory();
  torch::Tensor offsets;
  if (o.offsets) offsets = torch::zeros({T, mesh_vertices.rows(), 3}).requires_grad_(true);
  Deformer deform(model, registration, binding, trajectory, offsets, o.trajectory.pin_first_frame);

  const double trajectory_lr = o.trajectory.kind == TrajectoryKind::kMlp ? o.learning_rate : o.per_frame_learning_rate;
  std::vector<torch::optim::OptimizerParamGroup> groups;
  groups.emplace_back(trajectory->parameters(), std::make_unique<torch::optim::AdamOptions>(trajectory_lr));
  if (offsets.defined()) {
    groups.emplace_back(std::vector<torch::Tensor>{offsets}, std::make_unique<torch::optim::AdamOptions>(o.per_frame_learning_rate));
  }
  torch::optim::Adam adam(std::move(groups), torch::optim::AdamOptions(trajectory_lr));
  std::vector<double> base_rates;
  for (auto& group : adam.param_groups()) base_rates.push_back(static_cast<torch::optim::AdamOptions&>(group.options()).lr());
  // The schedule is a function of the iteration alone, so a resumed run follows it too.
  // The warm-up keeps the base rates; the cosine runs over the full fit's iterations.
  const int warmup = o.warmup_epochs > 0 ? static_cast<int>(std::ceil(o.warmup_epochs * T / std::min(o.batch, T))) : 0;
  const int total_iterations = warmup + o.iterations;
  const auto set_learning_rates = [&](int iteration) {
    const double progress = o.iterations > 1 ? static_cast<double>(std::max(0, iteration - warmup)) / (o.iterations - 1) : 1.0;
    const double factor = o.learning_rate_end + (1 - o.learning_rate_end) * 0.5 * (1 + std::cos(M_PI * progress));
    for (size_t g = 0; g < base_rates.size(); ++g) {
      static_cast<torch::optim::AdamOptions&>(adam.param_groups()[g].options()).lr(base_rates[g] * factor);
    }
  };

  const torch::Tensor faces = faces_of(mesh_faces);
  const int sil_h = static_cast<int>(obs.silhouettes.size(1)), sil_w = static_cast<int>(obs.silhouettes.size(2));
  const render::Camera sil_camera = obs.camera.resized(sil_w, sil_h);
  const body::PoseLimits limits = body::make_pose_limits(model.data());
  const bool twist_defined = std::all_of(body::kTorsoTwistSmplJoints.begin(), body::kTorsoTwistSmplJoints.end(),
                                         [&](int j) { return model.smpl_joints_valid()[j].item<bool>(); });
  torch::Tensor prior_joints;
  if (prior) prior_joints = torch::tensor(prior->model_joints(model.data()), torch::kInt64);
  std::unique_ptr<ArapEnergy> arap;
  if (offsets.defined() && o.arap_weight > 0) arap = std::make_unique<ArapEnergy>(mesh_vertices, mesh_faces);
  const torch::Tensor landmark_valid = model.blazepose_valid().to(torch::kFloat32).view({1, 33});

  // Frame 0's body, the registration, which the setup below measures the observations against.
  const Deformer::State frame0 = [&] {
    torch::NoGradGuard no_grad;
    return deform(torch::zeros({1}, torch::kInt64), false);
  }();

  // Landmark calibration on frame 0, the conditioning render of the registered mesh: BlazePose
  // puts some points (the hips most, ~2% of the image height) elsewhere than the model's
  // landmark map does, and left alone that bias pulls every frame's body off in depth. The
  // frame-0 difference of each confident landmark is removed from every frame.
  torch::Tensor observed_landmarks = obs.landmarks.clone();
  if (o.calibrate_landmarks) {
    torch::NoGradGuard no_grad;
    const torch::Tensor px = render::project_vertices(frame0.points.blazepose, {obs.camera}).pixels[0];  // (33,2)
    const torch::Tensor seen = (obs.landmarks[0].select(1, 2) > 0).to(torch::kFloat32) * landmark_valid[0];     // (33)
    observed_landmarks = calibrated_landmarks(obs.landmarks, px, seen, o.landmark_bias_follows_limbs);
    // Frame 0's bias as removed there (the limbs' too: their frame is frame 0's), for the log.
    const torch::Tensor bias = (obs.landmarks[0] - observed_landmarks[0]).slice(1, 0, 2);  // (33,2)
    result.landmark_bias_px = bias.norm(2, 1).max().item<double>();
    spdlog::info("tracking: landmark bias at frame 0 removed (largest {:.1f} px, mean {:.1f} px over {} landmarks{})",
                 result.landmark_bias_px, (bias.norm(2, 1).sum() / seen.sum().clamp_min(1)).item<double>(),
                 static_cast<int>(seen.sum().item<float>()), o.landmark_bias_follows_limbs ? "; the limbs' turned with them" : "");
    const auto bias_of = [&](int k) { return fmt::format("({:.1f}, {:.1f})", bias[k][0].item<double>(), bias[k][1].item<double>()); };
    spdlog::debug("tracking: frame-0 bias of the wrists {} {}, knees {} {}, ankles {} {} px", bias_of(15), bias_of(16),
                  bias_of(25), bias_of(26), bias_of(27), bias_of(28));
  }

  // Metric 3D landmarks (fit/world_landmark_targets.h).
  torch::Tensor observed_world, world_confidence;  // (T,33,3) body units, (T,33)
  const torch::Tensor cam_rotation = render::cam_from_world_rotations({obs.camera}, 1, torch::kFloat32)[0];  // (3,3)
  if (o.world_weight > 0 && obs.world_landmarks.defined()) {
    torch::NoGradGuard no_grad;
    const torch::Tensor model0 = torch::matmul(frame0.points.blazepose[0], cam_rotation.t());
    const WorldLandmarkTargets targets = make_world_landmark_targets(
        obs.world_landmarks, obs.landmarks.select(2, 2) * landmark_valid, model0, kPoseHoldBodyHeights,
        o.world_leg_depth, o.world_angle_window, o.world_spine_keep);
    if (!targets.points.defined()) {
      spdlog::warn("tracking: the 3D landmarks of frame 0 do not match the body (scale {:.3g}); their term is off", targets.scale);
    } else {
      observed_world = targets.points;
      world_confidence = targets.confidence;
      spdlog::info("tracking: 3D landmarks scaled by {:.3f} (metres to body units); frame 0 mean difference {:.3f} body heights",
                   targets.scale, targets.frame0_difference);
    }
  }
  // The 3D term's dead zone per point, where the legs' or the arms' differs from the others'.
  torch::Tensor world_zones;  // (33) body heights, or undefined: one zone for every point
  const double leg_zone = o.world_leg_dead_zone < 0 ? o.world_dead_zone : o.world_leg_dead_zone;
  const double arm_zone = o.world_arm_dead_zone < 0 ? o.world_dead_zone : o.world_arm_dead_zone;
  if (leg_zone != o.world_dead_zone || arm_zone != o.world_dead_zone) {
    world_zones = torch::full({33}, o.world_dead_zone, torch::kFloat32);
    world_zones.slice(0, kFirstArmPoint, kLeftHip).fill_(arm_zone);
    world_zones.slice(0, kFirstLegPoint).fill_(leg_zone);
  }
  // Torso angles of the 3D landmarks (fit/world_angle_targets.h).
  WorldAngleTargets observed_twist, observed_heading;
  const auto valid = [&](std::initializer_list<int64_t> points) {
    return std::all_of(points.begin(), points.end(), [&](int64_t k) { return landmark_valid[0][k].item<float>() > 0; });
  };
  if (obs.world_landmarks.defined()) {
    const torch::Tensor seen = obs.landmarks.select(2, 2) * landmark_valid;
    if (o.world_twist_weight > 0 && valid({11, 12, 23, 24})) {
      observed_twist = make_world_twist_targets(obs.world_landmarks, seen, o.world_angle_window);
    }
    if (o.world_heading_weight > 0 && valid({23, 24})) {
      observed_heading = make_world_hip_heading_targets(obs.world_landmarks, seen, o.world_angle_window);
    }
  }

  // The shading residual's weight per mesh vertex: more on the legs (shading_leg_weight).
  torch::Tensor shading_vertex_weight;  // (V) of the mesh, or undefined
  if (o.shading_weight > 0 && o.shading_leg_weight != 1.0) {
    shading_vertex_weight = leg_shading_weights(model.data(), binding, o.shading_leg_weight);
  }

  // Still feet: which foot points the video shows planted between consecutive frames.
  torch::Tensor foot_still;  // (T-1,4), columns kFootPoints
  const torch::Tensor foot_points = foot_point_indices();
  if (o.still_feet_weight > 0 && T > 1) {
    if (valid({kFootPoints[0], kFootPoints[1], kFootPoints[2], kFootPoints[3]})) {
      torch::NoGradGuard no_grad;
      foot_still = foot_contact_weights(obs.landmarks, obs.camera.height, obs.fps, obs.world_landmarks, o.foot_contacts);
      spdlog::info("tracking: still feet: {:.0f}% of the heels' and toes' frame pairs read as planted (weight > 0.5)",
                   100 * (foot_still > 0.5).to(torch::kFloat32).mean().item<double>());
    } else {
      spdlog::warn("tracking: {} maps no heels or toes to BlazePose points; the still-feet term is off", model.data().name);
    }
  }

  // The floor: the lowest of the feet's joints at frame 0 (the registration), up +y in the
  // normalised frame; heights in frame 0's vertical extent of the joints.
  torch::Tensor floor_joints;  // (4) SMPL indices of the ankles and feet
  double floor_height = 0, body_height = 1;
  if (o.floor_weight > 0) {
    std::vector<int64_t> feet;
    for (const char* name : {"left_ankle", "right_ankle", "left_foot", "right_foot"}) {
      feet.push_back(body::smpl_joint_index(name));
    }
    if (std::all_of(feet.begin(), feet.end(), [&](int64_t j) { return model.smpl_joints_valid()[j].item<bool>(); })) {
      torch::NoGradGuard no_grad;
      floor_joints = torch::tensor(feet, torch::kInt64);
      const torch::Tensor y0 = frame0.points.smpl[0].select(1, 1);  // (24)
      floor_height = y0.index_select(0, floor_joints).min().item<double>();
      body_height = std::max(1e-6, y0.max().item<double>() - floor_height);
      spdlog::info("tracking: floor at frame 0's feet (y {:.3f}); the feet's joints may sink {:.3f} below it", floor_height,
                   o.floor_tolerance * body_height);
    } else {
      spdlog::warn("tracking: {} maps no ankles or feet to SMPL joints; the floor term is off", model.data().name);
    }
  }

  // The divergence guard (fit/landmark_fit.h): the landmark fit of body points (T,33,3), and of
  // the trajectory as it stands (no output filter; keypoints only, in chunks).
  const auto landmark_fit_of = [&](const torch::Tensor& points) {
    const torch::Tensor px = render::project_vertices(points, {obs.camera}).pixels;
    return measure_landmark_fit(px, observed_landmarks, landmark_valid[0], obs.camera.height, o.poor_fit_threshold);
  };
  // The landmark fit of every frame's body points, from the residuals `residuals_of(begin, end)`
  // gives for frames [begin, end), keypoints only, in chunks.
  const auto fit_of_residuals = [&](const auto& residuals_of) {
    torch::NoGradGuard no_grad;
    std::vector<torch::Tensor> points;
    for (int64_t f = 0; f < T; f += 64) {
      const int64_t end = std::min<int64_t>(T, f + 64);
      const TrajectoryOutput r = residuals_of(f, end);
      points.push_back(deform.from_residuals(torch::arange(f, end, torch::kInt64), r, false).points.blazepose);
    }
    return landmark_fit_of(torch::cat(points));
  };
  const auto fit_of_trajectory = [&] {
    return fit_of_residuals([&](int64_t f, int64_t end) { return trajectory->forward(torch::arange(f, end, torch::kInt64)); });
  };
  // Every frame's residuals before the output filter, and through it: what the fit returns.
  const auto raw_residuals = [&] {
    torch::NoGradGuard no_grad;
    return trajectory->forward(torch::arange(T, torch::kInt64));
  };
  const auto filtered = [&](const TrajectoryOutput& all) {
    torch::NoGradGuard no_grad;
    const double sigma = o.output_smoothing_s * obs.fps;
    TrajectoryOutput r;
    r.pose_delta = gaussian_smooth_in_time(all.pose_delta, sigma, SequenceEdges::kOddReflect);
    r.rotation_delta = gaussian_smooth_in_time(all.rotation_delta, sigma, SequenceEdges::kOddReflect);
    r.translation_delta = gaussian_smooth_in_time(all.translation_delta, sigma, SequenceEdges::kOddReflect);
    return r;
  };
  // The fit of the track the tracker would return now, filter included: a jittery trajectory
  // the filter moves off its landmarks is judged as returned (the guard after the full fit).
  const auto fit_of_returned_track = [&] {
    const TrajectoryOutput r = filtered(raw_residuals());
    return fit_of_residuals([&](int64_t f, int64_t end) { return frames_of(r, f, end); });
  };
  // Tail averaging: the running sum of the trajectory's parameters over the full fit's last
  // average_tail of its iterations, and how many were summed (in the checkpoint).
  const int average_from =
      o.average_tail > 0 ? warmup + static_cast<int>(std::floor((1 - o.average_tail) * o.iterations)) : total_iterations;
  std::vector<torch::Tensor> average_sum;
  int average_count = 0;
  const auto accumulate_average = [&] {
    torch::NoGradGuard no_grad;
    const std::vector<torch::Tensor> now = trajectory->parameters();
    if (average_sum.empty()) {
      for (const torch::Tensor& p : now) average_sum.push_back(torch::zeros_like(p, torch::kFloat64));
    }
    for (size_t k = 0; k < now.size(); ++k) average_sum[k].add_(now[k].to(torch::kFloat64));
    ++average_count;
  };
  const auto clear_average = [&] {
    average_sum.clear();
    average_count = 0;
  };
  // The trajectory's parameters set to `values`, Adam's moments gone.
  const auto set_trajectory = [&](const std::vector<torch::Tensor>& values) {
    torch::NoGradGuard no_grad;
    const std::vector<torch::Tensor> to = trajectory->parameters();
    for (size_t k = 0; k < to.size(); ++k) to[k].copy_(values[k]);
    adam.state().clear();
  };
  // A fresh start: the trajectory initialised as a new one with `seed`, the offsets zero.
  const auto initialise_again = [&](uint64_t seed) {
    torch::manual_seed(seed);
    set_trajectory(make_trajectory()->parameters());
    clear_average();
    torch::NoGradGuard no_grad;
    if (offsets.defined()) offsets.zero_();
  };
  int attempt = 0;      // warm-ups started again in this fit
  int refits_done = 0;  // whole fits started again
  // The seed of the current start: fresh start k (warm-up restarts and refits alike) draws its
  // initialisation and batches with seed + 1000 k, out of reach of the next seeds' own starts.
  const auto start_seed = [&] {
    return o.seed + 1000ULL * static_cast<uint64_t>(refits_done * (o.restarts + 1) + attempt);
  };
  // The best warm-up so far that went wrong, by its share of poorly fit frames, and its
  // parameters (kept in the checkpoint, so that a resumed run chooses as an uninterrupted one).
  double best_share = 2;
  std::vector<torch::Tensor> best_parameters;
  // The best whole fit so far that ended poorly fit, by the same share (kept in the checkpoint).
  struct KeptFit {
    double share = 2;  // above 1: none kept
    std::vector<torch::Tensor> parameters;
    torch::Tensor offsets;
    std::vector<TrackingLogEntry> log;
    LandmarkFit warmup_fit;  // not in the checkpoint, as the warm-up's own is not
    int iterations = 0, restarts = 0;
    bool converged = false;
  } kept;

  // Resume.
  int start = 0;
  double previous_window = -1, window_sum = 0;
  if (o.resume && !o.checkpoint.empty() && std::filesystem::exists(o.checkpoint)) {
    torch::serialize::InputArchive archive;
    archive.load_from(o.checkpoint.string());
    // libtorch's load replaces a parameter by the archive's whatever its shape, and fails with
    // its own message on a missing one: a checkpoint of other trajectory settings (the MLPs'
    // width or depth, per-frame parameters) is refused here by name instead.
    std::vector<std::vector<int64_t>> shapes;
    for (const torch::Tensor& p : trajectory->parameters()) shapes.push_back(p.sizes().vec());
    const auto other_trajectory = [&](const std::string& why) {
      fail(ErrorCode::kBadValue, kStage, o.checkpoint.string(), "the checkpoint holds another trajectory than these settings "
           "make ({}; the MLPs' --mlp-hidden {} and --mlp-layers {}, or per-frame parameters): remove it or run without --resume",
           why, o.trajectory.hidden, o.trajectory.layers);
    };
    try {
      trajectory->load(archive);
    } catch (const c10::Error& e) {
      other_trajectory(std::string(e.what_without_backtrace()).substr(0, 120));
    }
    const std::vector<torch::Tensor> loaded = trajectory->parameters();
    for (size_t k = 0; k < loaded.size(); ++k) {
      if (loaded[k].sizes().vec() != shapes[k]) {
        other_trajectory(fmt::format("parameter {} is {} there, {} here", k, c10::str(loaded[k].sizes()),
                                     c10::str(c10::IntArrayRef(shapes[k]))));
      }
    }
    torch::Tensor meta, log;
    archive.read("meta", meta);
    archive.read("log", log);
    if (log.dim() != 2 || (log.size(0) > 0 && log.size(1) != kTermCount + 2)) {
      fail(ErrorCode::kBadValue, kStage, o.checkpoint.string(), "the checkpoint was written by another version of atu (its "
           "log has {} terms, this one {}): remove it or run without --resume", log.dim() == 2 ? log.size(1) - 2 : -1, kTermCount);
    }
    if (meta.size(0) < 4 || meta.size(0) > 10 || meta[1].item<int64_t>() != T) {
      fail(ErrorCode::kBadValue, kStage, o.checkpoint.string(), "the checkpoint is for {} frames, the video has {}",
           meta.size(0) > 1 ? meta[1].item<int64_t>() : -1, T);
    }
    if (offsets.defined()) {
      torch::Tensor saved;
      archive.read("offsets", saved);
      torch::NoGradGuard no_grad;
      offsets.copy_(saved);
    }
    adam.load(archive);
    start = static_cast<int>(meta[0].item<double>());
    previous_window = meta[2].item<double>();
    window_sum = meta[3].item<double>();
    if (meta.size(0) >= 5) attempt = static_cast<int>(meta[4].item<double>());
    if (meta.size(0) >= 6) best_share = meta[5].item<double>();
    if (best_share <= 1) {
      for (size_t k = 0; k < trajectory->parameters().size(); ++k) {
        torch::Tensor p;
        archive.read(fmt::format("best_parameter_{}", k), p);
        best_parameters.push_back(p);
      }
    }
    if (meta.size(0) >= 7) refits_done = static_cast<int>(meta[6].item<double>());
    if (meta.size(0) >= 8) kept.share = meta[7].item<double>();
    // A fit that had converged goes on to the guard, not to more iterations.
    if (meta.size(0) >= 9) result.converged = meta[8].item<double>() > 0;
    if (meta.size(0) >= 10) average_count = static_cast<int>(meta[9].item<double>());
    for (size_t k = 0; average_count > 0 && k < trajectory->parameters().size(); ++k) {
      torch::Tensor p;
      archive.read(fmt::format("average_parameter_{}", k), p);
      average_sum.push_back(p);
    }
    if (kept.share <= 1) {
      for (size_t k = 0; k < trajectory->parameters().size(); ++k) {
        torch::Tensor p;
        archive.read(fmt::format("kept_parameter_{}", k), p);
        kept.parameters.push_back(p);
      }
      if (offsets.defined()) archive.read("kept_offsets", kept.offsets);
      torch::Tensor kept_log, kept_meta;
      archive.read("kept_log", kept_log);
      archive.read("kept_meta", kept_meta);
      kept.log = log_entries(kept_log);
      kept.iterations = static_cast<int>(kept_meta[0].item<double>());
      kept.restarts = static_cast<int>(kept_meta[1].item<double>());
      kept.converged = kept_meta[2].item<double>() > 0;
    }
    result.log = log_entries(log);
    result.resumed_at = start;
    spdlog::info("tracking: resumed from {} at iteration {}", o.checkpoint.string(), start);
  }
  const auto save_checkpoint = [&](int iteration) {
    if (o.checkpoint.empty()) return;
    torch::serialize::OutputArchive archive;
    trajectory->save(archive);
    if (offsets.defined()) archive.write("offsets", offsets.detach());
    adam.save(archive);
    archive.write("meta", torch::tensor({static_cast<double>(iteration), static_cast<double>(T), previous_window, window_sum,
                                         static_cast<double>(attempt), best_share, static_cast<double>(refits_done),
                                         kept.share, result.converged ? 1.0 : 0.0, static_cast<double>(average_count)},
                                        torch::kFloat64));
    for (size_t k = 0; average_count > 0 && k < average_sum.size(); ++k) {
      archive.write(fmt::format("average_parameter_{}", k), average_sum[k]);
    }
    for (size_t k = 0; k < best_parameters.size(); ++k) archive.write(fmt::format("best_parameter_{}", k), best_parameters[k]);
    if (kept.share <= 1) {
      for (size_t k = 0; k < kept.parameters.size(); ++k) archive.write(fmt::format("kept_parameter_{}", k), kept.parameters[k]);
      if (kept.offsets.defined()) archive.write("kept_offsets", kept.offsets);
      archive.write("kept_log", log_tensor(kept.log));
      archive.write("kept_meta", torch::tensor({static_cast<double>(kept.iterations), static_cast<double>(kept.restarts),
                                                kept.converged ? 1.0 : 0.0},
                                               torch::kFloat64));
    }
    archive.write("log", log_tensor(result.log));
    const std::filesystem::path tmp = o.checkpoint.string() + ".tmp";
    std::filesystem::create_directories(o.checkpoint.parent_path().empty() ? "." : o.checkpoint.parent_path());
    try {
      archive.save_to(tmp.string());
    } catch (const std::exception& e) {  // c10::Error on a full disk or a read-only folder
      std::error_code ec;
      std::filesystem::remove(tmp, ec);
      fail(ErrorCode::kIo, kStage, o.checkpoint.string(), "cannot write the checkpoint (disk full?): {}",
           std::string(e.what()).substr(0, 200));
    }
    std::filesystem::rename(tmp, o.checkpoint);
  };

  Progress progress(io.progress_label, total_iterations);
  progress.set(start);
  int it = start, steps = 0;
  for (;;) {  // a whole fit, and again when the guard starts it over
    for (; !result.converged && it < total_iterations; ++it) {
      if (o.stop_after >= 0 && steps >= o.stop_after) {
        result.interrupted = true;
        break;
      }
      if (it == warmup && warmup > 0) {
        ScopedTimer timer(result.timings, "divergence guard");
        LandmarkFit fit = fit_of_trajectory();
        const double share = fit.measured > 0 ? static_cast<double>(fit.poor.size()) / fit.measured : 0.0;
        const double px = obs.camera.height;
        if (fit.measured > 0) {
          spdlog::info("tracking: after the warm-up the landmarks lie {:.1f} px from the body's (median frame; 90% within {:.1f}, "
                       "worst {:.1f}); {} of {} frames beyond {:.0f} px",
                       fit.median * px, fit.p90 * px, fit.worst * px, fit.poor.size(), fit.measured, o.poor_fit_threshold * px);
        }
        const bool diverged = share > o.diverged_fraction;
        if (diverged && share < best_share) {
          best_share = share;
          best_parameters.clear();
          for (const torch::Tensor& p : trajectory->parameters()) best_parameters.push_back(p.detach().clone());
        }
        if (diverged && attempt < o.restarts) {
          ++attempt;
          spdlog::warn("tracking: the warm-up went wrong ({} of {} frames' landmarks more than {:.0f} px from the body's: frames {}); "
                       "starting it again from a fresh initialisation (seed {}; restart {} of at most {})",
                       fit.poor.size(), fit.measured, o.poor_fit_threshold * px, frame_runs(fit.poor), start_seed(), attempt,
                       o.restarts);
          initialise_again(start_seed());
          result.log.clear();
          it = -1;  // the loop's ++ starts the warm-up again
          progress.set(0);
          continue;
        }
        if (diverged) {
          if (share > best_share) {
            set_trajectory(best_parameters);
            fit = fit_of_trajectory();
          }
          if (attempt == 0) {
            spdlog::warn("tracking: the warm-up went wrong ({} of {} frames poorly fit: frames {}); without restarts the full fit "
                         "goes on from it, and its result may be poor there",
                         fit.poor.size(), fit.measured, frame_runs(fit.poor));
          } else {
            spdlog::warn("tracking: every warm-up went wrong ({} attempts); the full fit goes on from the best ({} of {} frames "
                         "poorly fit: frames {}), and its result may be poor there",
                         attempt + 1, fit.poor.size(), fit.measured, frame_runs(fit.poor));
          }
        }
        result.warmup_fit = std::move(fit);
      }
      const torch::Tensor frames = batch_frames(T, o.batch, start_seed(), it);
      if (o.learning_rate_end != 1.0) set_learning_rates(it);
      const int64_t B = frames.size(0);
      const bool warming_up = it < warmup;  // landmark terms only: no mesh, no render
      std::array<torch::Tensor, kTermCount> terms;
      Deformer::State s;
      {
        ScopedTimer timer(result.timings, warming_up ? "deform (keypoints; warm-up)" : "deform (body + binding)");
        s = deform(frames, !warming_up);
      }
      torch::Tensor lm;  // (B,33,3) the body's BlazePose points, for the 2D and the 3D term
      {
        ScopedTimer timer(result.timings, "term joints");
        const torch::Tensor observed = observed_landmarks.index_select(0, frames);
        lm = s.points.blazepose;
        const torch::Tensor px = render::project_vertices(lm, {obs.camera}).pixels;
        terms[0] = o.joint_weight * geman_mcclure_landmarks(px, observed.slice(2, 0, 2), observed.select(2, 2) * landmark_valid,
                                                            obs.camera.height, o.gm_sigma);
      }
      // The body's BlazePose points in camera axes, for the 3D term and the hip heading.
      const torch::Tensor lm_camera =
          observed_world.defined() || observed_heading.angle.defined() ? torch::matmul(lm, cam_rotation.t()) : torch::Tensor();
      if (observed_world.defined()) {
        ScopedTimer timer(result.timings, "term world");
        terms[9] = o.world_weight * geman_mcclure_centred_3d(lm_camera, observed_world.index_select(0, frames),
                                                             world_confidence.index_select(0, frames), kLeftHip, kRightHip,
                                                             o.world_sigma, o.world_dead_zone, world_zones);
      }
      const double angle_zone = o.world_angle_zone_deg * M_PI / 180.0, angle_sigma = kWorldAngleSigmaDeg * M_PI / 180.0;
      if (observed_twist.angle.defined()) {
        ScopedTimer timer(result.timings, "term world twist");
        terms[12] = o.world_twist_weight * angle_beyond_zone(body::blazepose_torso_twist(lm), observed_twist.angle.index_select(0, frames),
                                                             observed_twist.confidence.index_select(0, frames), angle_zone, angle_sigma);
      }
      if (observed_heading.angle.defined()) {
        ScopedTimer timer(result.timings, "term world heading");
        terms[13] = o.world_heading_weight * angle_beyond_zone(hip_heading(lm_camera),
                                                               observed_heading.angle.index_select(0, frames),
                                                               observed_heading.confidence.index_select(0, frames), angle_zone,
                                                               angle_sigma);
      }
      // The shading term's raster also gives the silhouette term's hard mask.
      const bool shading = !warming_up && o.shading_weight > 0 && obs.intensity.defined();
      LambertRender lambert;
      if (shading) {
        ScopedTimer timer(result.timings, "term shading (render)");
        lambert = render_lambert(s.mesh, faces, sil_camera, sil_h, sil_w, o.shading, shading_vertex_weight);
      }
      if (!warming_up) {
        ScopedTimer timer(result.timings, "term silhouette");
        const torch::Tensor target = obs.silhouettes.index_select(0, frames);
        if (o.debias_silhouette) {
          // A dense mesh's soft silhouette spills past the outline (many sub-pixel faces add up
          // outside it), and BCE against a hard mask then shrinks the body (measured: a still
          // video drifted 0.4 body heights away from the camera in 20 steps). The values are the
          // hard render of the same mesh, the gradient the soft one's (silhouette_mismatch), so
          // the soft one is needed only where the hard one and the mask differ.
          torch::Tensor hard;
          if (shading) {
            hard = lambert.mask.to(target.scalar_type());
          } else {
            torch::NoGradGuard no_grad;
            hard = torch::zeros_like(target);
            for (int64_t b = 0; b < B; ++b) {
              const torch::Tensor v = s.mesh[b].detach().contiguous();
              const Image mask = render::render_mask(Eigen::Map<const MatX3f>(v.data_ptr<float>(), v.size(0), 3), mesh_faces, sil_camera);
              auto h = hard.accessor<float, 3>();
              for (int y = 0; y < sil_h; ++y) {
                for (int x = 0; x < sil_w; ++x) h[b][y][x] = mask.at(x, y)[0] > 0 ? 1.0f : 0.0f;
              }
            }
          }
          const torch::Tensor alpha =
              render::soft_silhouette(s.mesh, faces, {sil_camera}, sil_h, sil_w, o.silhouette, hard != target);
          terms[1] = o.silhouette_weight * silhouette_mismatch(alpha, hard, target);
        } else {
          const torch::Tensor alpha = render::soft_silhouette(s.mesh, faces, {sil_camera}, sil_h, sil_w, o.silhouette);
          terms[1] = o.silhouette_weight * silhouette_bce(alpha, target);
        }
      }
      if (shading) {
        ScopedTimer timer(result.timings, "term shading");
        terms[10] = o.shading_weight * shading_loss(lambert, obs.intensity.index_select(0, frames),
                                                    obs.silhouettes.index_select(0, frames), o.shading);
      }
      if (!warming_up && features && o.feature_weight > 0) {
        ScopedTimer timer(result.timings, "term features");
        terms[2] = o.feature_weight * features(frames, s.mesh);
      }
      torch::Tensor joints;  // (B,24,3), for both temporal terms
      if (o.temporal_weight > 0 || o.acceleration_weight > 0) joints = s.points.smpl;
      if (o.temporal_weight > 0) {
        ScopedTimer timer(result.timings, "term temporal");
        terms[3] = o.temporal_weight * (temporal_difference(s.translation) + temporal_difference(s.rotation) +
                                        temporal_difference(s.pose) + temporal_difference(joints));
      }
      if (o.acceleration_weight > 0) {
        ScopedTimer timer(result.timings, "term acceleration");
        // Second differences per (1/30 s)^2, so that a weight means the same physical
        // acceleration at any frame rate; the loss squares them.
        const double per_30fps_squared = std::pow(obs.fps / 30.0, 4);
        terms[11] = o.acceleration_weight * per_30fps_squared *
                    (temporal_acceleration(joints) + temporal_acceleration(s.translation));
      }
      if (o.bending_weight > 0) {
        ScopedTimer timer(result.timings, "term bending");
        terms[4] = o.bending_weight * body::extreme_bending_loss(limits, s.pose).mean();
      }
      if (o.pose_weight > 0) {
        ScopedTimer timer(result.timings, "term pose prior");
        terms[5] = o.pose_weight * (prior ? prior->encode(s.pose.index_select(1, prior_joints)).first.pow(2).sum(-1).mean()
                                          : (s.pose - deform.pose0()).pow(2).sum({1, 2}).mean());
      }
      if (o.limit_weight > 0 || o.twist_weight > 0) {
        ScopedTimer timer(result.timings, "term limits");
        terms[8] = o.limit_weight * body::joint_limit_loss(limits, s.pose).mean();
        if (o.twist_weight > 0 && twist_defined) {
          terms[8] = terms[8] + o.twist_weight * body::torso_twist_loss(s.points.smpl, kMaxTorsoTwistDeg * M_PI / 180.0).mean();
        }
      }
      if (floor_joints.defined()) {
        ScopedTimer timer(result.timings, "term floor");
        terms[14] = o.floor_weight * floor_penetration(s.points.smpl.index_select(1, floor_joints), floor_height, body_height,
                                                       o.floor_tolerance);
      }
      if (foot_still.defined() && B > 1) {
        ScopedTimer timer(result.timings, "term still feet");
        // Body heights are the normalised frame's unit.
        terms[15] = o.still_feet_weight * weighted_displacement(lm.index_select(1, foot_points),
                                                               foot_still.index_select(0, frames.slice(0, 0, -1)), 1.0);
      }
      if (arap && !warming_up) {
        ScopedTimer timer(result.timings, "term arap");
        terms[6] = o.arap_weight * (*arap)(s.mesh);
      }
      if (offsets.defined() && o.offset_weight > 0) {
        terms[7] = o.offset_weight * offsets.index_select(0, frames).pow(2).sum(-1).mean();
      }
      torch::Tensor loss = torch::zeros({});
      for (const auto& t : terms) {
        if (t.defined()) loss = loss + t;
      }
      {
        ScopedTimer timer(result.timings, warming_up ? "backward + step (warm-up)" : "backward + step");
        adam.zero_grad();
        loss.backward();
        adam.step();
      }
      const double value = loss.item<double>();
      if (!std::isfinite(value)) fail(ErrorCode::kInternal, kStage, "", "the loss became {} at iteration {}", value, it);
      ++steps;
      io.steps = steps;
      const int done = it + 1;
      if (done > average_from) accumulate_average();
      if (done % o.log_every == 0 || done == total_iterations) {
        TrackingLogEntry e;
        e.iteration = done;
        e.total = value;
        for (int k = 0; k < kTermCount; ++k) e.terms.emplace_back(kTerms[k], terms[k].defined() ? terms[k].item<double>() : 0.0);
        std::string line;
        for (const auto& [name, v] : e.terms) {
          if (v != 0) line += fmt::format(" {} {:.3e}", name, v);
        }
        spdlog::debug("tracking {}: loss {:.4e};{}", done, value, line);
        result.log.push_back(e);
        progress.set_status(fmt::format("loss {:.4f}", value));
      }
      progress.set(done);
      if (!warming_up) window_sum += value;  // convergence is judged on the full fit alone
      if (!warming_up && o.converge_window > 0 && (done - warmup) % o.converge_window == 0) {
        const double mean = window_sum / o.converge_window;
        window_sum = 0;
        const bool converged = previous_window > 0 && loss_window_converged(previous_window, mean) &&
                               schedule_lets_fit_stop(done - warmup, o.iterations, o.learning_rate_end);
        previous_window = mean;
        if (converged) {
          result.converged = true;
          it = done;
          if (o.checkpoint_every > 0 && done % o.checkpoint_every == 0) save_checkpoint(done);
          break;
        }
      }
      if (o.checkpoint_every > 0 && done % o.checkpoint_every == 0) save_checkpoint(done);
    }
    if (result.interrupted) break;
    // The fit's parameters become their tail average (again on a resumed finished run: the same).
    if (average_count > 0) {
      std::vector<torch::Tensor> average;
      for (const torch::Tensor& sum : average_sum) average.push_back(sum / average_count);
      set_trajectory(average);
      spdlog::debug("tracking: the trajectory is the average of its last {} iterations", average_count);
    }
    // The divergence guard after the full fit.
    LandmarkFit fit;
    {
      ScopedTimer timer(result.timings, "divergence guard");
      fit = fit_of_returned_track();
    }
    const double share = fit.measured > 0 ? static_cast<double>(fit.poor.size()) / fit.measured : 0.0;
    if (share <= o.refit_fraction) break;
    const double px = obs.camera.height;
    if (refits_done < o.refits) {
      if (share < kept.share) {
        torch::NoGradGuard no_grad;
        kept.share = share;
        kept.parameters.clear();
        for (const torch::Tensor& p : trajectory->parameters()) kept.parameters.push_back(p.detach().clone());
        kept.offsets = offsets.defined() ? offsets.detach().clone() : torch::Tensor();
        kept.log = result.log;
        kept.warmup_fit = result.warmup_fit;
        kept.iterations = it;
        kept.restarts = attempt;
        kept.converged = result.converged;
      }
      ++refits_done;
      attempt = 0;
      best_share = 2;
      best_parameters.clear();
      spdlog::warn("tracking: the full fit went wrong ({} of {} frames' landmarks more than {:.0f} px from the body's at "
                   "its end: frames {}); starting the whole fit again from a fresh initialisation (seed {}; refit {} of at "
                   "most {})",
                   fit.poor.size(), fit.measured, o.poor_fit_threshold * px, frame_runs(fit.poor), start_seed(), refits_done,
                   o.refits);
      initialise_again(start_seed());
      result.log.clear();
      result.warmup_fit = {};
      result.converged = false;
      previous_window = -1;
      window_sum = 0;
      it = 0;
      progress.set(0);
      save_checkpoint(0);
      continue;
    }
    if (kept.share <= share) {  // the first fit with the fewest
      set_trajectory(kept.parameters);
      if (offsets.defined()) {
        torch::NoGradGuard no_grad;
        offsets.copy_(kept.offsets);
      }
      result.log = kept.log;
      result.warmup_fit = kept.warmup_fit;
      it = kept.iterations;
      attempt = kept.restarts;
      result.converged = kept.converged;
    }
    if (o.refits > 0) {
      spdlog::warn("tracking: every full fit went wrong ({} fits); the first with the fewest poorly fit frames "
                   "({:.0f}% of the frames) is returned",
                   refits_done + 1, 100 * std::min(share, kept.share));
    }
    break;
  }
  result.iterations = it;
  result.refits = refits_done;
  if (!result.interrupted) {
    progress.finish();
    save_checkpoint(it);
  }
  if (!result.log.empty()) {
    std::string line;
    for (const auto& [name, value] : result.log.back().terms) {
      if (value != 0) line += fmt::format(" {} {:.3e}", name, value);
    }
    spdlog::info("tracking: {} iterations{};{}", it, result.converged ? " (converged)" : "", line);
  }

  // Every frame, in batch-sized chunks.
  torch::NoGradGuard no_grad;
  ScopedTimer timer(result.timings, "final evaluation");
  const TrajectoryOutput raw = raw_residuals();
  if (io.raw) *io.raw = raw;
  const TrajectoryOutput residuals = filtered(raw);
  std::vector<torch::Tensor> pose, rotation, translation, body_v, joints, mesh, blazepose;
  for (int f = 0; f < T; f += o.batch) {
    const int64_t end = std::min(T, f + o.batch);
    const torch::Tensor frames = torch::arange(f, end, torch::kInt64);
    const Deformer::State s = deform.from_residuals(frames, frames_of(residuals, f, end));
    pose.push_back(s.pose);
    rotation.push_back(s.rotation);
    translation.push_back(s.translation);
    body_v.push_back(s.body.vertices);
    joints.push_back(s.points.smpl);
    mesh.push_back(s.mesh);
    blazepose.push_back(s.points.blazepose);
  }
  result.betas = registration.betas.clone();
  result.scale = registration.scale;
  result.pose = torch::cat(pose);
  result.global_rotation = torch::cat(rotation);
  result.translation = torch::cat(translation);
  result.body_vertices = torch::cat(body_v);
  result.body_joints = torch::cat(joints);
  result.mesh_vertices = torch::cat(mesh);
  result.body_landmarks = torch::cat(blazepose);
  result.landmark_targets = observed_landmarks;
  result.restarts = attempt;
  result.landmark_fit = landmark_fit_of(result.body_landmarks);
  {
    const LandmarkFit& fit = result.landmark_fit;
    const double px = obs.camera.height;
    if (fit.measured > 0) {
      spdlog::info("tracking: the landmarks lie {:.1f} px from the tracked body's (median frame; 90% within {:.1f}, worst {:.1f})",
                   fit.median * px, fit.p90 * px, fit.worst * px);
    } else {
      spdlog::info("tracking: no frame has {} confident landmarks: the fit's check measured nothing", kMinFitLandmarks);
    }
    if (!fit.poor.empty()) {
      spdlog::warn("tracking: {} of {} frames are poorly fit (their landmarks more than {:.0f} px from the body's): frames {}",
                   fit.poor.size(), fit.measured, o.poor_fit_threshold * px, frame_runs(fit.poor));
    }
  }
  if (!torch::isfinite(result.mesh_vertices).all().item<bool>()) {
    fail(ErrorCode::kInternal, kStage, "", "the tracked meshes hold NaN or Inf");
  }
  return result;
}

// The per-frame refinement's options: the MLPs' fit's, on per-frame parameters, without a
// warm-up or fresh starts (a fresh start would repeat the same start), its own checkpoint. It
// resumes only where the MLPs' fit resumed finished (`steps_taken` 0): a refinement checkpoint
// beside an MLPs' fit run again belongs to another start.
TrackerOptions refinement_options(const TrackerOptions& o, const TrackingResult& mlps, int steps_taken) {
  TrackerOptions r = o;
  r.trajectory.kind = TrajectoryKind::kPerFrame;
  r.iterations = refine_iterations_of(o);
  r.per_frame_learning_rate = o.refine_learning_rate;
  r.refine_iterations = 0;
  r.warmup_epochs = 0;
  r.restarts = 0;
  r.refits = 0;
  r.average_tail = 0;
  if (!o.checkpoint.empty()) r.checkpoint = o.checkpoint.string() + ".refine";
  if (o.stop_after >= 0) r.stop_after = std::max(0, o.stop_after - steps_taken);
  r.resume = o.resume && mlps.resumed_at >= 0 && steps_taken == 0;
  return r;
}

double poor_share(const LandmarkFit& fit) {
  return fit.measured > 0 ? static_cast<double>(fit.poor.size()) / fit.measured : 0.0;
}

}  // namespace

int refine_iterations_of(const TrackerOptions& o) {
  return o.refine_iterations < 0 ? o.iterations : o.refine_iterations;
}

TrackingResult track(const body::BodyModel& model, const Registration& registration, const Binding& binding,
                     const MatX3f& mesh_vertices, const MatX3i& mesh_faces, const TrackingObservations& obs,
                     const body::PosePrior* prior, const TrackerOptions& o, const FeatureTerm& features) {
  check_inputs(model, binding, mesh_vertices, obs);
  const bool refine = refine_iterations_of(o) > 0 && o.trajectory.kind == TrajectoryKind::kMlp;
  TrajectoryOutput mlp_residuals;
  StageIo mlp_io;
  mlp_io.raw = refine ? &mlp_residuals : nullptr;
  TrackingResult mlps = fit_trajectory(model, registration, binding, mesh_vertices, mesh_faces, obs, prior, o, features, mlp_io);
  if (!refine || mlps.interrupted) return mlps;

  spdlog::info("tracking: refining per-frame parameters from the MLPs' trajectory ({} iterations at most)",
               refine_iterations_of(o));
  StageIo refine_io;
  refine_io.initial = &mlp_residuals;
  refine_io.progress_label = "refining";
  const Stopwatch refine_watch;
  TrackingResult refined = fit_trajectory(model, registration, binding, mesh_vertices, mesh_faces, obs, prior,
                                          refinement_options(o, mlps, mlp_io.steps), features, refine_io);
  // The divergence guard: a refinement that leaves more frames poorly fit than the guard allows,
  // and more than the MLPs' track, is not kept. What it cost is still reported.
  const double before = poor_share(mlps.landmark_fit), after = poor_share(refined.landmark_fit);
  if (!refined.interrupted && after > o.refit_fraction && after > before) {
    spdlog::warn("tracking: the per-frame refinement left {:.0f}% of the frames poorly fit against the MLPs' {:.0f}%; the MLPs' "
                 "track is returned", 100 * after, 100 * before);
    mlps.refine_iterations_rejected = refined.iterations;
    mlps.timings.add("refinement not kept", refine_watch.seconds());
    return mlps;
  }
  refined.refine_iterations = refined.iterations;
  refined.resumed_at = refined.resumed_at >= 0 ? mlps.iterations + refined.resumed_at : mlps.resumed_at;
  refined.iterations += mlps.iterations;
  for (TrackingLogEntry& e : refined.log) e.iteration += mlps.iterations;
  refined.log.insert(refined.log.begin(), mlps.log.begin(), mlps.log.end());
  for (const auto& [name, entry] : mlps.timings.entries()) refined.timings.add(name, entry.seconds, entry.calls);
  refined.warmup_fit = mlps.warmup_fit;
  refined.restarts = mlps.restarts;
  refined.refits = mlps.refits;
  return refined;
}

}  // namespace atu::fit
