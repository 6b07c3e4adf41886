#include "atu/fit/tracker.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <functional>
#include <memory>

#include "atu/body/body_model.h"
#include "atu/body/default_body.h"
#include "atu/body/joint_names.h"
#include "atu/body/retarget.h"
#include "atu/core/error.h"
#include "atu/core/runtime.h"
#include "atu/core/testing.h"
#include "atu/geometry/normalize.h"
#include "atu/io/bvh.h"
#include "atu/render/project.h"
#include "atu/render/shade.h"

namespace atu::fit {
namespace {
namespace fs = std::filesystem;

MatX3f matrix_of(const torch::Tensor& t) {
  const torch::Tensor c = t.detach().contiguous();
  return Eigen::Map<const MatX3f>(c.data_ptr<float>(), c.size(0), 3);
}

torch::Tensor normalise(const torch::Tensor& x, const geometry::Normalization& n) {
  Eigen::Matrix3f r = n.rotation;
  const torch::Tensor R = torch::from_blob(r.data(), {3, 3}).clone().t();
  return n.scale * torch::matmul(x, R.t()) + torch::tensor({n.offset.x(), n.offset.y(), n.offset.z()});
}

// A short synthetic sequence: the default body plays 8 frames of CMU 01_01 (local joint
// rotations, 10 fps unless asked) in place, seen from 60 degrees to its left at 96x160; observations are the exact
// projected landmarks and rendered masks, the registration the exact rest pose.
struct Sequence {
  body::BodyModel model{body::default_body()};
  geometry::Normalization norm;
  MatX3f rest;  // normalised
  Registration registration;
  Binding binding;
  TrackingObservations obs;
  torch::Tensor gt_joints;  // (T,24,3) normalised
};

std::unique_ptr<Sequence> make_sequence(double fps = 10) {
  const fs::path clip = atu::testing::assimp_models_dir() / "BVH" / "01_01.bvh";
  if (!fs::exists(clip)) return nullptr;
  configure_runtime();  // single-threaded OpenBLAS, as the atu executable runs
  auto s = std::make_unique<Sequence>();
  torch::NoGradGuard no_grad;
  const body::BodyModel& model = s->model;
  body::RetargetOptions retarget;
  retarget.fps = fps;
  retarget.start_s = 1.5;
  retarget.duration_s = 8 / fps;
  const body::BodyMotion motion = body::retarget_bvh(io::read_bvh(clip), model.data(), retarget);
  const int T = motion.num_frames();
  torch::Tensor pose = motion.pose.clone();
  pose.select(1, 0).zero_();
  // Frame 0 is the rest pose, as the conditioning render is.
  pose[0].zero_();
  const geometry::TriangleMesh rest_mesh{model.data().template_vertices, model.data().faces};
  s->norm = geometry::compute_normalization(rest_mesh, geometry::UpAxis::kPosY);
  s->rest = s->norm.apply(model.data().template_vertices);
  const body::BodyOutput gt = model.forward(torch::zeros({T, model.num_shapes()}), pose);
  s->gt_joints = normalise(model.smpl_joints(gt), s->norm);
  const torch::Tensor gt_vertices = normalise(gt.vertices, s->norm);
  Registration& r = s->registration;
  r.betas = torch::zeros({model.num_shapes()});
  r.pose = torch::zeros({model.num_joints(), 3});
  Eigen::Matrix3f rot = s->norm.rotation;
  r.global_rotation = torch::from_blob(rot.data(), {3, 3}).clone().t();
  r.translation = torch::tensor({s->norm.offset.x(), s->norm.offset.y(), s->norm.offset.z()});
  r.scale = s->norm.scale;
  r.body_vertices = s->rest;
  s->binding = bind_mesh(s->rest, model.data().faces, s->rest, model.data().faces);
  render::CameraSettings settings;
  settings.width = 96;
  settings.height = 160;
  settings.azimuth_deg = 60;  // the jump's arm swing is mostly in depth from the front
  s->obs.camera = render::make_camera(s->rest, settings);
  s->obs.fps = fps;
  const torch::Tensor lm = normalise(model.blazepose_landmarks(gt), s->norm);
  const torch::Tensor px = render::project_vertices(lm, {s->obs.camera}).pixels;
  s->obs.landmarks = torch::cat({px, torch::ones({T, 33, 1})}, 2).contiguous();
  // BlazePose-like metric landmarks: camera axes, metres (a 1.7 m person), hip-centred.
  const torch::Tensor cam_rotation = torch::from_blob(s->obs.camera.cam_from_world_rotation.data(), {3, 3}).t().clone();
  const torch::Tensor lm_cam = torch::matmul(lm, cam_rotation.t()) * 1.7f;
  s->obs.world_landmarks = (lm_cam - 0.5 * (lm_cam.select(1, 23) + lm_cam.select(1, 24)).unsqueeze(1)).contiguous();
  s->obs.silhouettes = torch::zeros({T, 80, 48});
  s->obs.intensity = torch::zeros({T, 80, 48});  // the conditioning look, as the video shows it
  const render::Camera small = s->obs.camera.resized(48, 80);
  for (int t = 0; t < T; ++t) {
    const Image mask = render::render_mask(matrix_of(gt_vertices[t]), model.data().faces, small);
    const Image shaded = render::render_shaded(matrix_of(gt_vertices[t]), model.data().faces, small);
    auto a = s->obs.silhouettes.accessor<float, 3>();
    auto g = s->obs.intensity.accessor<float, 3>();
    for (int y = 0; y < 80; ++y) {
      for (int x = 0; x < 48; ++x) {
        a[t][y][x] = mask.at(x, y)[0] > 0 ? 1.0f : 0.0f;
        g[t][y][x] = shaded.at(x, y)[0] / 255.0f;
      }
    }
  }
  return s;
}

double mpjpe(const torch::Tensor& joints, const torch::Tensor& gt) {
  return ((joints - joints.select(1, 0).unsqueeze(1)) - (gt - gt.select(1, 0).unsqueeze(1))).norm(2, -1).mean().item<double>();
}

TrackerOptions quick_options() {
  TrackerOptions o;
  o.iterations = 150;
  o.converge_window = 0;
  o.log_every = 10;
  o.world_weight = 0.0;  // each test turns on the terms it is about (the 3D landmarks: their own test)
  o.world_twist_weight = 0.0;
  o.world_heading_weight = 0.0;
  o.output_smoothing_s = 0.0;  // and the output filter
  o.warmup_epochs = 0.0;       // and the landmark warm-up
  o.refine_iterations = 0;     // and the per-frame refinement
  return o;
}

// The tracker on a test sequence, without a pose prior.
TrackingResult track_sequence(const Sequence& s, const TrackerOptions& o) {
  return track(s.model, s.registration, s.binding, s.rest, s.model.data().faces, s.obs, nullptr, o);
}

TEST(Tracker, LowersJointErrorFromTheRegistrationAndKeepsFrameZero) {
  auto s = make_sequence();
  if (!s) GTEST_SKIP() << "assimp-testmodels not installed";
  const TrackerOptions o = quick_options();
  const TrackingResult r = track_sequence(*s, o);
  const torch::Tensor rest_joints = normalise(s->model.smpl_joints(s->model.rest(s->model.zero_betas(1))), s->norm).expand_as(s->gt_joints);
  const double before = mpjpe(rest_joints, s->gt_joints), after = mpjpe(r.body_joints, s->gt_joints);
  std::printf("MPJPE (normalised units): registration held %.4f, tracked %.4f after %d iterations\n", before, after, r.iterations);
  for (const auto& e : {r.log.front(), r.log.back()}) {
    std::printf("iteration %d:", e.iteration);
    for (const auto& [name, v] : e.terms) std::printf(" %s %.3e", name.c_str(), v);
    std::printf("\n");
  }
  std::printf("%s", r.timings.report().c_str());
  EXPECT_LT(after, 0.6 * before);
  EXPECT_LT((r.body_joints[0] - s->gt_joints[0]).abs().max().item<double>(), 1e-4);  // frame 0 pinned
  EXPECT_EQ(r.log.size(), 15u);
  EXPECT_TRUE(r.timings.entries().count("term silhouette"));
  EXPECT_TRUE(torch::isfinite(r.mesh_vertices).all().item<bool>());
}

TEST(Tracker, MetricLandmarksResolveDepthThatTwoDimensionsLeaveOpen) {
  auto s = make_sequence();
  if (!s) GTEST_SKIP() << "assimp-testmodels not installed";
  TrackerOptions o = quick_options();
  const TrackingResult plain = track_sequence(*s, o);
  o.world_weight = 1.0;
  const TrackingResult metric = track_sequence(*s, o);
  const double without = mpjpe(plain.body_joints, s->gt_joints), with = mpjpe(metric.body_joints, s->gt_joints);
  std::printf("MPJPE (normalised units): 2D landmarks and silhouettes %.4f, with metric 3D landmarks %.4f\n", without, with);
  EXPECT_LT(with, 0.8 * without);
  EXPECT_GT(metric.log.back().terms[9].second, 0.0);
  EXPECT_EQ(metric.log.back().terms[9].first, "world");
  EXPECT_TRUE(metric.timings.entries().count("term world"));
  // With the torso's angles from the same landmarks (their pull: world_angle_targets_test and
  // tracking_losses_test): logged and timed, and no worse here, where the torso does not turn.
  o.world_twist_weight = o.world_heading_weight = 1.0;
  const TrackingResult angles = track_sequence(*s, o);
  const double with_angles = mpjpe(angles.body_joints, s->gt_joints);
  std::printf("MPJPE (normalised units): with the torso's twist and hip heading too %.4f\n", with_angles);
  EXPECT_LT(with_angles, 0.8 * without);
  EXPECT_EQ(angles.log.back().terms[12].first, "world_twist");
  EXPECT_EQ(angles.log.back().terms[13].first, "world_heading");
  EXPECT_TRUE(angles.timings.entries().count("term world twist"));
  EXPECT_TRUE(angles.timings.entries().count("term world heading"));
  EXPECT_TRUE(torch::isfinite(angles.mesh_vertices).all().item<bool>());
  // Refused when they do not fit the landmarks.
  TrackingObservations bad = s->obs;
  bad.world_landmarks = s->obs.world_landmarks.clone();
  bad.world_landmarks[1][12][2] = std::nanf("");
  o.iterations = 1;
  EXPECT_THROW(track(s->model, s->registration, s->binding, s->rest, s->model.data().faces, bad, nullptr, o), Error);
}

TEST(Tracker, ShadingResolvesDepthThatTwoDimensionsLeaveOpen) {
  auto s = make_sequence();
  if (!s) GTEST_SKIP() << "assimp-testmodels not installed";
  TrackerOptions o = quick_options();
  o.shading_weight = 0.0;
  const TrackingResult plain = track_sequence(*s, o);
  o.shading_weight = TrackerOptions{}.shading_weight;  // the default's, with its occlusion edges left out
  const TrackingResult shaded = track_sequence(*s, o);
  const double without = mpjpe(plain.body_joints, s->gt_joints), with = mpjpe(shaded.body_joints, s->gt_joints);
  std::printf("MPJPE (normalised units): landmarks and silhouettes %.4f, with shading %.4f\n", without, with);
  EXPECT_LT(with, 0.8 * without);
  EXPECT_EQ(shaded.log.back().terms[10].first, "shading");
  EXPECT_GT(shaded.log.back().terms[10].second, 0.0);
  EXPECT_TRUE(shaded.timings.entries().count("term shading"));
  EXPECT_TRUE(torch::isfinite(shaded.mesh_vertices).all().item<bool>());
  // Refused when the grey levels do not fit the silhouettes.
  TrackingObservations bad = s->obs;
  bad.intensity = s->obs.intensity.slice(1, 0, 40).contiguous();
  o.iterations = 1;
  EXPECT_THROW(track(s->model, s->registration, s->binding, s->rest, s->model.data().faces, bad, nullptr, o), Error);
}

// The lowest of the feet's joints per frame (T), normalised units (+y up).
torch::Tensor lowest_foot(const torch::Tensor& joints) {
  std::vector<int64_t> feet;
  for (const char* name : {"left_ankle", "right_ankle", "left_foot", "right_foot"}) feet.push_back(body::smpl_joint_index(name));
  return std::get<0>(joints.index_select(1, torch::tensor(feet, torch::kInt64)).select(2, 1).min(1));
}

TEST(Tracker, FloorTermKeepsTheFeetFromSinkingBelowFrameZerosFloor) {
  auto s = make_sequence();
  if (!s) GTEST_SKIP() << "assimp-testmodels not installed";
  // Every landmark of frames 1-7 observed 12 px lower (of 160) than the truth: the body follows
  // them down, and its feet sink below frame 0's floor; the floor term holds them.
  TrackingObservations lower = s->obs;
  lower.landmarks = s->obs.landmarks.clone();
  lower.landmarks.slice(0, 1).select(2, 1).add_(12.0);
  // The landmark warm-up (nothing rendered, so quick), then one full step.
  TrackerOptions o = quick_options();
  o.warmup_epochs = 100;
  o.iterations = 1;
  const TrackingResult sunk = track(s->model, s->registration, s->binding, s->rest, s->model.data().faces, lower, nullptr, o);
  o.floor_weight = 100.0;  // off by default (tracker.h)
  const TrackingResult kept = track(s->model, s->registration, s->binding, s->rest, s->model.data().faces, lower, nullptr, o);
  const double floor = lowest_foot(s->gt_joints)[0].item<double>();
  const double height = s->gt_joints[0].select(1, 1).max().item<double>() - floor;
  const double sunk_below = (floor - lowest_foot(sunk.body_joints)).max().item<double>() / height;
  const double kept_below = (floor - lowest_foot(kept.body_joints)).max().item<double>() / height;
  std::printf("deepest foot below frame 0's floor (body heights): without the floor term %.4f, with it %.4f\n", sunk_below,
              kept_below);
  EXPECT_GT(sunk_below, 0.03);
  EXPECT_LT(kept_below, 0.5 * sunk_below);
  EXPECT_LT(kept_below, 2 * TrackerOptions().floor_tolerance);
  EXPECT_LT((kept.body_joints[0] - s->gt_joints[0]).abs().max().item<double>(), 1e-4);  // frame 0 still the registration
  EXPECT_EQ(kept.log.back().terms[14].first, "floor");
  EXPECT_TRUE(kept.timings.entries().count("term floor"));
  EXPECT_FALSE(sunk.timings.entries().count("term floor"));
  EXPECT_TRUE(torch::isfinite(kept.mesh_vertices).all().item<bool>());
}

TEST(Tracker, StillFeetTermHoldsPlantedFeetThatTheThreeDLandmarksMoveInDepth) {
  auto s = make_sequence(30);
  if (!s) GTEST_SKIP() << "assimp-testmodels not installed";
  // A still video (every frame shows frame 0) whose 3D landmarks put the legs' points (25-32)
  // a different depth each frame, 0.1 m on average (past the 3D term's dead zone): the 2D
  // landmarks leave the feet free along their camera rays and the 3D term moves them; the
  // still-feet term holds the heels and toes, which the images show still.
  TrackingObservations still = s->obs;
  const int64_t T = still.frames();
  still.landmarks = s->obs.landmarks.slice(0, 0, 1).expand({T, 33, 3}).contiguous();
  still.world_landmarks = s->obs.world_landmarks.slice(0, 0, 1).expand({T, 33, 3}).contiguous();
  torch::manual_seed(11);
  still.world_landmarks.slice(1, 25).select(2, 2).add_(0.12 * torch::randn({T, 8}));
  still.world_landmarks[0] = s->obs.world_landmarks[0];
  TrackerOptions o = quick_options();
  o.world_weight = 0.2;
  o.world_leg_depth = false;
  o.warmup_epochs = 100;  // the landmark warm-up alone (nothing rendered, so quick), then one full step
  o.iterations = 1;
  const TrackingResult free = track(s->model, s->registration, s->binding, s->rest, s->model.data().faces, still, nullptr, o);
  o.still_feet_weight = 10.0;
  const TrackingResult held = track(s->model, s->registration, s->binding, s->rest, s->model.data().faces, still, nullptr, o);
  std::vector<int64_t> feet;
  for (const char* name : {"left_ankle", "right_ankle", "left_foot", "right_foot"}) feet.push_back(body::smpl_joint_index(name));
  const auto sliding = [&](const TrackingResult& r) {  // mean frame-to-frame displacement of the feet's joints
    const torch::Tensor f = r.body_joints.index_select(1, torch::tensor(feet, torch::kInt64));
    return (f.slice(0, 1) - f.slice(0, 0, -1)).norm(2, -1).mean().item<double>();
  };
  std::printf("feet's mean displacement per frame (normalised units): without the still-feet term %.4f, with it %.4f\n",
              sliding(free), sliding(held));
  EXPECT_GT(sliding(free), 0.002);
  EXPECT_LT(sliding(held), 0.5 * sliding(free));
  EXPECT_EQ(held.log.back().terms[15].first, "still_feet");
  EXPECT_TRUE(held.timings.entries().count("term still feet"));
  EXPECT_FALSE(free.timings.entries().count("term still feet"));
  EXPECT_TRUE(torch::isfinite(held.mesh_vertices).all().item<bool>());
}

// Acceleration error as the benchmark computes it (second differences of pelvis-relative
// joints), in normalised units per frame^2, from frame 1 on (frame 0 is the rest pose, the
// clip starts at frame 1).
double acceleration_error(const torch::Tensor& joints, const torch::Tensor& gt) {
  const auto acc = [](const torch::Tensor& j) {
    const torch::Tensor x = (j - j.select(1, 0).unsqueeze(1)).slice(0, 1);
    return x.slice(0, 2) - 2 * x.slice(0, 1, -1) + x.slice(0, 0, -2);
  };
  return (acc(joints) - acc(gt)).norm(2, -1).mean().item<double>();
}

// A 30-fps sequence whose landmarks jitter as a detector's do (4 px per frame at 96x160),
// tracked without the acceleration term and the output filter, then with `change` applied to
// the options; prints and returns both runs' acceleration errors and MPJPE.
struct JitterRuns {
  std::unique_ptr<Sequence> sequence;
  TrackingResult before, after;
  double jitter_before = 0, jitter_after = 0, mpjpe_before = 0, mpjpe_after = 0;
};
JitterRuns track_jittery_sequence(const std::function<void(TrackerOptions&)>& change, const char* what) {
  JitterRuns runs;
  runs.sequence = make_sequence(30);
  if (!runs.sequence) return runs;
  Sequence& s = *runs.sequence;
  torch::manual_seed(7);
  s.obs.landmarks.slice(2, 0, 2).add_(4.0 * torch::randn({s.obs.frames(), 33, 2}));
  TrackerOptions o = quick_options();
  o.acceleration_weight = 0.0;
  // Nor the shading: the synthetic frames' shading is exact, and at the default weight it holds
  // the track against the landmarks' noise by itself (the acceleration term then lowered the
  // jitter by 7%, not the 20% asked).
  o.shading_weight = 0.0;
  runs.before = track(s.model, s.registration, s.binding, s.rest, s.model.data().faces, s.obs, nullptr, o);
  change(o);
  runs.after = track(s.model, s.registration, s.binding, s.rest, s.model.data().faces, s.obs, nullptr, o);
  runs.jitter_before = acceleration_error(runs.before.body_joints, s.gt_joints);
  runs.jitter_after = acceleration_error(runs.after.body_joints, s.gt_joints);
  runs.mpjpe_before = mpjpe(runs.before.body_joints, s.gt_joints);
  runs.mpjpe_after = mpjpe(runs.after.body_joints, s.gt_joints);
  std::printf("acceleration error (normalised units / frame^2): %.4f without %s, %.4f with; MPJPE %.4f, %.4f\n",
              runs.jitter_before, what, runs.jitter_after, runs.mpjpe_before, runs.mpjpe_after);
  return runs;
}

// The term keeps the track from following the noise.
TEST(Tracker, AccelerationTermLowersTheJitterOfTheTrack) {
  const JitterRuns r = track_jittery_sequence([](TrackerOptions& o) { o.acceleration_weight = 100.0; }, "the term");
  if (!r.sequence) GTEST_SKIP() << "assimp-testmodels not installed";
  EXPECT_LT(r.jitter_after, 0.8 * r.jitter_before);
  EXPECT_LT(r.mpjpe_after, 1.1 * r.mpjpe_before);
  EXPECT_EQ(r.after.log.back().terms[11].first, "acceleration");
  EXPECT_GT(r.after.log.back().terms[11].second, 0.0);
  EXPECT_TRUE(r.after.timings.entries().count("term acceleration"));
}

TEST(Tracker, OutputFilterLowersTheJitterOfTheTrackAndKeepsFrameZero) {
  const JitterRuns r = track_jittery_sequence([](TrackerOptions& o) { o.output_smoothing_s = 0.05; }, "the filter");
  if (!r.sequence) GTEST_SKIP() << "assimp-testmodels not installed";
  const Sequence& s = *r.sequence;
  const TrackingResult& filtered = r.after;
  EXPECT_LT(r.jitter_after, 0.8 * r.jitter_before);
  EXPECT_LT(r.mpjpe_after, 1.1 * r.mpjpe_before);
  EXPECT_LT((filtered.body_joints[0] - s.gt_joints[0]).abs().max().item<double>(), 1e-4);  // frame 0 still pinned
  // The parameters are the filtered trajectory's, and the joints are theirs.
  EXPECT_GT((filtered.body_joints - r.before.body_joints).abs().max().item<double>(), 1e-4);
  const int64_t T = s.obs.frames();
  const body::BodyOutput again = s.model.forward(filtered.betas.view({1, -1}).expand({T, -1}), filtered.pose, filtered.global_rotation,
                                                 filtered.translation, torch::full({T}, static_cast<float>(filtered.scale)));
  EXPECT_LT((s.model.smpl_joints(again) - filtered.body_joints).abs().max().item<double>(), 1e-4);
  EXPECT_TRUE(torch::isfinite(filtered.mesh_vertices).all().item<bool>());
}

// Runs `o` whole, then killed after `stop_after` iterations and resumed from its last
// checkpoint; expects the resumed run to start at `resumed_at` and end as the whole one did.
void expect_resume_ends_like_the_whole_run(const Sequence& s, TrackerOptions o, const std::string& name, int stop_after,
                                           int resumed_at) {
  const fs::path dir = atu::testing::fresh_temp_dir(name);
  o.checkpoint = dir / "a.pt";
  const TrackingResult whole = track(s.model, s.registration, s.binding, s.rest, s.model.data().faces, s.obs, nullptr, o);
  o.checkpoint = dir / "b.pt";
  o.stop_after = stop_after;
  EXPECT_TRUE(track(s.model, s.registration, s.binding, s.rest, s.model.data().faces, s.obs, nullptr, o).interrupted);
  o.stop_after = -1;
  o.resume = true;
  const TrackingResult resumed = track(s.model, s.registration, s.binding, s.rest, s.model.data().faces, s.obs, nullptr, o);
  EXPECT_EQ(resumed.resumed_at, resumed_at);
  EXPECT_EQ(resumed.iterations, whole.iterations);
  EXPECT_TRUE(torch::allclose(resumed.mesh_vertices, whole.mesh_vertices, 1e-5, 1e-6))
      << (resumed.mesh_vertices - whole.mesh_vertices).abs().max().item<double>();
  EXPECT_EQ(resumed.log.size(), whole.log.size());
}

TEST(Tracker, ResumedRunEndsLikeAnUninterruptedOne) {
  auto s = make_sequence();
  if (!s) GTEST_SKIP() << "assimp-testmodels not installed";
  TrackerOptions o = quick_options();
  o.iterations = 40;
  o.checkpoint_every = 10;
  o.offsets = true;  // offsets and ARAP go through the checkpoint too
  expect_resume_ends_like_the_whole_run(*s, o, "tracker_resume", 25, 20);  // killed at 25: the last checkpoint is at 20
}

TEST(Tracker, TailAveragingReturnsTheMeanOfTheLastIteratesAndResumesInsideItsWindow) {
  auto s = make_sequence();
  if (!s) GTEST_SKIP() << "assimp-testmodels not installed";
  TrackerOptions o = quick_options();
  o.iterations = 40;
  o.checkpoint_every = 10;
  const TrackingResult last = track_sequence(*s, o);
  // A window of one iteration is the last iterate itself.
  o.average_tail = 0.025;
  EXPECT_TRUE(torch::equal(track_sequence(*s, o).mesh_vertices, last.mesh_vertices));
  // Averaged over the last half: another track, still finite, frame 0 still the registration.
  o.average_tail = 0.5;
  const TrackingResult averaged = track_sequence(*s, o);
  EXPECT_GT((averaged.body_joints - last.body_joints).abs().max().item<double>(), 1e-5);
  EXPECT_LT((averaged.body_joints[0] - last.body_joints[0]).abs().max().item<double>(), 1e-6);
  EXPECT_TRUE(torch::isfinite(averaged.mesh_vertices).all().item<bool>());
  // The running sum goes through the checkpoint: killed at 25 (the window opened at 20).
  expect_resume_ends_like_the_whole_run(*s, o, "tracker_average_resume", 25, 20);
}

// The per-frame refinement starts where the MLPs ended: at a learning rate of 0 it returns
// the MLPs' track; at the default one it lowers the loss they ended at, frame 0 kept. (On this
// sequence's exact 2D observations without the 3D landmarks, a lower loss is not a lower joint
// error: depth is free. The benchmark measures that: README, Tracking.)
TEST(Tracker, PerFrameRefinementStartsAtTheMlpsTrackAndLowersTheirLoss) {
  auto s = make_sequence();
  if (!s) GTEST_SKIP() << "assimp-testmodels not installed";
  TrackerOptions o = quick_options();
  o.iterations = 40;
  o.output_smoothing_s = 0.05;  // the filter applies to the refined track as to the MLPs'
  const TrackingResult mlps = track_sequence(*s, o);
  EXPECT_EQ(mlps.refine_iterations, 0);
  o.refine_iterations = 60;
  o.refine_learning_rate = 0;
  o.per_frame_learning_rate = 1.0;  // the per-frame baselines' rate, not the refinement's
  const TrackingResult still = track_sequence(*s, o);
  EXPECT_EQ(still.refine_iterations, 60);
  EXPECT_EQ(still.iterations, 100);
  EXPECT_TRUE(torch::allclose(still.body_joints, mlps.body_joints, 1e-5, 1e-6))
      << (still.body_joints - mlps.body_joints).abs().max().item<double>();
  o.refine_learning_rate = TrackerOptions{}.refine_learning_rate;
  o.per_frame_learning_rate = TrackerOptions{}.per_frame_learning_rate;
  const TrackingResult refined = track_sequence(*s, o);
  const double before = mpjpe(mlps.body_joints, s->gt_joints), after = mpjpe(refined.body_joints, s->gt_joints);
  std::printf("MPJPE (normalised units): the MLPs' %.4f after %d iterations, refined %.4f after %d more; loss %.4f -> %.4f\n",
              before, mlps.iterations, after, refined.refine_iterations, mlps.log.back().total, refined.log.back().total);
  // The batch holds all 8 frames, so a step's loss is the whole sequence's.
  EXPECT_LT(refined.log.back().total, 0.95 * mlps.log.back().total);
  EXPECT_LT((refined.body_joints[0] - s->gt_joints[0]).abs().max().item<double>(), 1e-4);  // frame 0 pinned
  // One log over both fits, in iteration order: the MLPs' 4 entries, then the refinement's 6.
  ASSERT_EQ(refined.log.size(), 10u);
  for (size_t k = 1; k < refined.log.size(); ++k) EXPECT_GT(refined.log[k].iteration, refined.log[k - 1].iteration);
  EXPECT_EQ(refined.log.back().iteration, 100);
  // A per-frame fit has nothing to refine.
  o.trajectory.kind = TrajectoryKind::kPerFrame;
  EXPECT_EQ(track_sequence(*s, o).refine_iterations, 0);
}

// A refinement that throws the body off its landmarks (a learning rate of 1, ~700x the default's) is
// not kept: the MLPs' track comes back, and what the refinement ran and cost is still reported.
// By default the refinement runs as many iterations as the MLPs' fit; a count given is kept.
TEST(Tracker, TheRefinementRunsAsManyIterationsAsTheMlpsFitUnlessToldOtherwise) {
  TrackerOptions o;
  EXPECT_EQ(o.refine_iterations, -1);
  EXPECT_EQ(refine_iterations_of(o), o.iterations);
  o.iterations = 40;
  EXPECT_EQ(refine_iterations_of(o), 40);
  o.refine_iterations = 0;
  EXPECT_EQ(refine_iterations_of(o), 0);
  o.refine_iterations = 25;
  EXPECT_EQ(refine_iterations_of(o), 25);
}

TEST(Tracker, ARefinementTheGuardDoesNotKeepReturnsTheMlpsTrackAndReportsItsCost) {
  auto s = make_sequence();
  if (!s) GTEST_SKIP() << "assimp-testmodels not installed";
  TrackerOptions o = quick_options();
  o.iterations = 40;
  const TrackingResult mlps = track_sequence(*s, o);
  o.refine_iterations = 30;
  o.refine_learning_rate = 1.0;
  const TrackingResult r = track_sequence(*s, o);
  std::printf("poorly fit frames: the MLPs' %zu of %d\n", mlps.landmark_fit.poor.size(), mlps.landmark_fit.measured);
  EXPECT_EQ(r.refine_iterations, 0);
  EXPECT_EQ(r.refine_iterations_rejected, 30);
  EXPECT_EQ(r.iterations, mlps.iterations);
  EXPECT_TRUE(torch::allclose(r.body_joints, mlps.body_joints, 1e-5, 1e-6));
  EXPECT_EQ(r.log.size(), mlps.log.size());
  ASSERT_EQ(r.timings.entries().count("refinement not kept"), 1u);
  EXPECT_GT(r.timings.entries().at("refinement not kept").seconds, 0.0);
  EXPECT_EQ(mlps.refine_iterations_rejected, 0);
}

// Killed during the refinement (after the MLPs' 20 and 15 of its own; its last checkpoint at
// 10), a resumed run takes the MLPs' finished fit from their checkpoint and the refinement from
// its own, and ends as the whole run did.
TEST(Tracker, ARunKilledDuringTheRefinementResumesThereAndEndsLikeTheWholeRun) {
  auto s = make_sequence();
  if (!s) GTEST_SKIP() << "assimp-testmodels not installed";
  TrackerOptions o = quick_options();
  o.iterations = 20;
  o.refine_iterations = 20;
  o.checkpoint_every = 10;
  expect_resume_ends_like_the_whole_run(*s, o, "tracker_refine_resume", 35, 30);
  // Beside an MLPs' fit that runs again (its checkpoint gone), the refinement's checkpoint is not
  // taken up: it started from other MLPs.
  const fs::path dir = atu::testing::fresh_temp_dir("tracker_refine_stale");
  o.checkpoint = dir / "a.pt";
  const TrackingResult whole = track_sequence(*s, o);
  ASSERT_TRUE(fs::exists(dir / "a.pt.refine"));
  fs::remove(dir / "a.pt");
  o.resume = true;
  const TrackingResult again = track_sequence(*s, o);
  EXPECT_EQ(again.resumed_at, -1);
  EXPECT_EQ(again.iterations, whole.iterations);
}

TEST(Tracker, ACheckpointOfAnotherTrajectoryIsRefusedByName) {
  auto s = make_sequence();
  if (!s) GTEST_SKIP() << "assimp-testmodels not installed";
  TrackerOptions o = quick_options();
  o.iterations = 10;
  o.checkpoint_every = 2;
  o.stop_after = 3;
  o.trajectory.hidden = 32;
  o.checkpoint = atu::testing::fresh_temp_dir("tracker_other_trajectory") / "a.pt";
  ASSERT_TRUE(track_sequence(*s, o).interrupted);
  o.resume = true;
  const auto expect_refused = [&](const TrackerOptions& other) {
    try {
      track_sequence(*s, other);
      ADD_FAILURE() << "resumed a checkpoint of another trajectory";
    } catch (const Error& e) {
      std::printf("refused: %s\n", e.what());
      EXPECT_EQ(e.path(), o.checkpoint.string());
      EXPECT_NE(std::string(e.what()).find("another trajectory"), std::string::npos) << e.what();
    }
  };
  TrackerOptions narrower = o;
  narrower.trajectory.hidden = 16;  // the same names, other shapes
  expect_refused(narrower);
  TrackerOptions deeper = o;
  deeper.trajectory.layers = 5;  // a layer's parameters missing
  expect_refused(deeper);
  TrackerOptions per_frame = o;
  per_frame.trajectory.kind = TrajectoryKind::kPerFrame;
  expect_refused(per_frame);
  // The same settings resume.
  o.stop_after = -1;
  EXPECT_EQ(track_sequence(*s, o).resumed_at, 2);
}

TEST(Tracker, AWindowHasConvergedWhenItsMeanLossMovedLessThanTheToleranceEitherWay) {
  EXPECT_TRUE(loss_window_converged(1.0, 0.9995));   // improved by 0.05%
  EXPECT_TRUE(loss_window_converged(1.0, 1.0005));   // rose by 0.05%: noise on a plateau
  EXPECT_FALSE(loss_window_converged(1.0, 0.99));    // still improving
  EXPECT_FALSE(loss_window_converged(1.0, 1.01));    // rising: a fit going wrong, not a settled one
  EXPECT_FALSE(loss_window_converged(1.0, 1.5));
  EXPECT_TRUE(loss_window_converged(2e-3, 2.001e-3, 1e-3));  // relative, not absolute
  EXPECT_FALSE(loss_window_converged(2e-3, 2.01e-3, 1e-3));
}

TEST(Tracker, ASettledWindowEndsTheFitOnlyInTheSchedulesSecondHalf) {
  EXPECT_FALSE(schedule_lets_fit_stop(400, 1200, 0.1));  // MakeHuman's dance stopped here and went wrong
  EXPECT_FALSE(schedule_lets_fit_stop(599, 1200, 0.1));
  EXPECT_TRUE(schedule_lets_fit_stop(600, 1200, 0.1));
  EXPECT_TRUE(schedule_lets_fit_stop(1000, 1200, 0.1));
  EXPECT_TRUE(schedule_lets_fit_stop(200, 1200, 1.0));  // no decay: nothing to wait for
}

TEST(Tracker, ResumingAFitThatConvergedReturnsItWithoutIteratingFurther) {
  auto s = make_sequence();
  if (!s) GTEST_SKIP() << "assimp-testmodels not installed";
  TrackerOptions o = quick_options();
  o.iterations = 400;
  // A slow fit, whose loss settles as soon as the rule lets it stop (at the default rate the
  // loss may still move by more than the rule's 0.1% per window at 400).
  o.learning_rate = 1e-4;
  o.converge_window = 10;
  o.checkpoint_every = 10;
  o.checkpoint = atu::testing::fresh_temp_dir("tracker_converged_resume") / "a.pt";
  const TrackingResult whole = track_sequence(*s, o);
  ASSERT_TRUE(whole.converged) << "the test needs a fit that converges before " << o.iterations << " iterations";
  ASSERT_LT(whole.iterations, o.iterations);
  // Resumed from the finished run's checkpoint (a run killed while writing its output).
  o.resume = true;
  const TrackingResult resumed = track_sequence(*s, o);
  EXPECT_EQ(resumed.resumed_at, whole.iterations);
  EXPECT_TRUE(resumed.converged);
  EXPECT_EQ(resumed.iterations, whole.iterations);
  EXPECT_EQ(resumed.log.size(), whole.log.size());
  EXPECT_TRUE(torch::equal(resumed.mesh_vertices, whole.mesh_vertices))
      << (resumed.mesh_vertices - whole.mesh_vertices).abs().max().item<double>();
}

TEST(Tracker, LandmarkWarmupMovesTheBodyWithoutRenderingAndResumesAcrossItsEnd) {
  auto s = make_sequence();
  if (!s) GTEST_SKIP() << "assimp-testmodels not installed";
  const torch::Tensor rest_joints = normalise(s->model.smpl_joints(s->model.rest(s->model.zero_betas(1))), s->norm).expand_as(s->gt_joints);
  TrackerOptions o = quick_options();
  o.world_weight = 0.2;
  o.warmup_epochs = 60;  // 8 frames in batches of 8: 60 iterations
  o.iterations = 1;  // the last iteration renders; the warm-up alone must have moved the body
  const TrackingResult warm = track_sequence(*s, o);
  const double before = mpjpe(rest_joints, s->gt_joints), after = mpjpe(warm.body_joints, s->gt_joints);
  std::printf("MPJPE (normalised units): registration held %.4f, after a 60-iteration landmark warm-up %.4f\n", before, after);
  EXPECT_LT(after, 0.8 * before);
  EXPECT_EQ(warm.iterations, 61);
  ASSERT_EQ(warm.log.size(), 7u);  // every 10, and the last
  for (size_t i = 0; i + 1 < warm.log.size(); ++i) {
    EXPECT_EQ(warm.log[i].terms[1].second, 0.0) << "silhouette rendered at warm-up iteration " << warm.log[i].iteration;
    EXPECT_GT(warm.log[i].terms[9].second, 0.0) << "no 3D term at warm-up iteration " << warm.log[i].iteration;
  }
  EXPECT_GT(warm.log.back().terms[1].second, 0.0);
  EXPECT_EQ(warm.timings.entries().at("term silhouette").calls, 1);
  EXPECT_LT((warm.body_joints[0] - s->gt_joints[0]).abs().max().item<double>(), 1e-4);  // frame 0 pinned
  EXPECT_TRUE(torch::isfinite(warm.mesh_vertices).all().item<bool>());
  // The divergence guard measured the warm-up and the output, found nothing and restarted nothing.
  EXPECT_EQ(warm.restarts, 0);
  EXPECT_EQ(warm.warmup_fit.measured, 8);
  EXPECT_TRUE(warm.warmup_fit.poor.empty());
  EXPECT_EQ(warm.landmark_fit.measured, 8);
  EXPECT_TRUE(warm.landmark_fit.poor.empty()) << frame_runs(warm.landmark_fit.poor);
  EXPECT_TRUE(warm.timings.entries().count("divergence guard"));

  // Killed after the warm-up's last checkpoint and resumed: as if never stopped.
  o.warmup_epochs = 15;
  o.iterations = 25;
  o.checkpoint_every = 10;
  expect_resume_ends_like_the_whole_run(*s, o, "tracker_warmup_resume", 18, 10);  // the checkpoint at 10 is inside the warm-up
}

// Frames [first, last) get landmarks no body can meet: points strewn over the image (96x160).
void strew_landmarks(Sequence& s, int first, int last) {
  for (int t = first; t < last; ++t) {
    for (int k = 0; k < 33; ++k) {
      s.obs.landmarks[t][k][0] = static_cast<float>((k * 37 + t * 11) % 96);
      s.obs.landmarks[t][k][1] = static_cast<float>((k * 53 + t * 29) % 160);
    }
  }
}

TEST(Tracker, AWarmupThatGoesWrongStartsAgainAndTheOutputSaysWhichFramesArePoorlyFit) {
  auto s = make_sequence();
  if (!s) GTEST_SKIP() << "assimp-testmodels not installed";
  // Half the frames stay poorly fit whatever the start, so every warm-up "goes wrong".
  strew_landmarks(*s, 4, 8);
  TrackerOptions o = quick_options();
  o.warmup_epochs = 15;  // 15 iterations per warm-up
  o.iterations = 5;
  o.restarts = 2;
  o.refits = 0;  // the whole fit's own guard: the next test
  const TrackingResult r = track_sequence(*s, o);
  EXPECT_EQ(r.restarts, 2);
  EXPECT_EQ(r.iterations, 20);
  EXPECT_EQ(r.warmup_fit.measured, 8);
  for (int t = 4; t < 8; ++t) {
    EXPECT_NE(std::find(r.warmup_fit.poor.begin(), r.warmup_fit.poor.end(), t), r.warmup_fit.poor.end()) << t;
    EXPECT_NE(std::find(r.landmark_fit.poor.begin(), r.landmark_fit.poor.end(), t), r.landmark_fit.poor.end()) << t;
  }
  EXPECT_LT(r.landmark_fit.error[0].item<float>(), o.poor_fit_threshold);  // frame 0: the registration
  EXPECT_GT(r.landmark_fit.error[5].item<float>(), o.poor_fit_threshold);
  EXPECT_TRUE(torch::isfinite(r.mesh_vertices).all().item<bool>());
  EXPECT_EQ(r.log.size(), 2u);  // the kept attempt's: iterations 10 and 20 (the earlier attempts' are gone)
  // Without restarts it only says so.
  o.restarts = 0;
  EXPECT_EQ(track_sequence(*s, o).restarts, 0);
  // Killed in the third attempt (15 + 15 + 7 steps; its checkpoint at 10 holds the attempt and
  // the best one so far) and resumed: as if never stopped.
  o.restarts = 2;
  o.checkpoint_every = 10;
  expect_resume_ends_like_the_whole_run(*s, o, "tracker_restart_resume", 37, 10);
}

TEST(Tracker, AFullFitThatEndsPoorlyFitStartsAgainAndTheFirstWithTheFewestPoorFramesIsReturned) {
  auto s = make_sequence();
  if (!s) GTEST_SKIP() << "assimp-testmodels not installed";
  // Half the frames stay poorly fit whatever the start, here at the end of every full fit (the
  // warm-up's guard is off).
  strew_landmarks(*s, 4, 8);
  TrackerOptions o = quick_options();
  o.warmup_epochs = 15;
  o.iterations = 5;
  o.restarts = 0;
  o.refits = 0;
  const TrackingResult first = track_sequence(*s, o);
  EXPECT_EQ(first.refits, 0);  // without refits it only says so
  for (int t = 4; t < 8; ++t) {
    EXPECT_NE(std::find(first.landmark_fit.poor.begin(), first.landmark_fit.poor.end(), t), first.landmark_fit.poor.end()) << t;
  }
  o.refits = 2;
  const TrackingResult r = track_sequence(*s, o);
  EXPECT_EQ(r.refits, 2);
  EXPECT_EQ(r.restarts, 0);
  EXPECT_EQ(r.iterations, 20);
  EXPECT_EQ(r.log.size(), 2u);  // the returned fit's: iterations 10 and 20
  EXPECT_EQ(r.landmark_fit.poor, first.landmark_fit.poor);
  EXPECT_EQ(r.warmup_fit.measured, 8);  // the returned fit's warm-up
  EXPECT_EQ(r.warmup_fit.poor, first.warmup_fit.poor);
  EXPECT_TRUE(torch::isfinite(r.mesh_vertices).all().item<bool>());
  // All three fits leave frames 4-7 poorly fit, so the first is returned as it was.
  EXPECT_TRUE(torch::allclose(r.mesh_vertices, first.mesh_vertices, 1e-5, 1e-6))
      << (r.mesh_vertices - first.mesh_vertices).abs().max().item<double>();
  // Killed in the third fit (20 + 20 + 13 steps; its checkpoint at 10 holds the refits done and
  // the fit kept) and resumed: as if never stopped.
  o.checkpoint_every = 10;
  expect_resume_ends_like_the_whole_run(*s, o, "tracker_refit_resume", 53, 10);
}

TEST(Tracker, TheGuardAfterTheFullFitJudgesTheTrackAsTheOutputFilterReturnsIt) {
  auto s = make_sequence();
  if (!s) GTEST_SKIP() << "assimp-testmodels not installed";
  TrackerOptions o = quick_options();
  o.warmup_epochs = 15;
  o.iterations = 5;
  o.restarts = 0;
  o.refits = 1;
  const TrackingResult sound = track_sequence(*s, o);
  ASSERT_EQ(sound.refits, 0);
  ASSERT_TRUE(sound.landmark_fit.poor.empty());
  // A filter far wider than the clip moves the returned track off the landmarks the fit met:
  // the guard sees that track, not the trajectory before the filter.
  o.output_smoothing_s = 10.0;
  const TrackingResult r = track_sequence(*s, o);
  EXPECT_GT(r.landmark_fit.poor.size(), static_cast<size_t>(o.refit_fraction * r.landmark_fit.measured));
  EXPECT_EQ(r.refits, 1);
  EXPECT_TRUE(torch::isfinite(r.mesh_vertices).all().item<bool>());
}

TEST(Tracker, FramesWithoutAPersonDropTheirLandmarksWithoutNaN) {
  auto s = make_sequence();
  if (!s) GTEST_SKIP() << "assimp-testmodels not installed";
  TrackerOptions o = quick_options();
  o.iterations = 30;
  s->obs.landmarks.select(0, 3).select(1, 2).zero_();  // frame 3: nobody found
  TrackingResult r = track_sequence(*s, o);
  EXPECT_TRUE(torch::isfinite(r.mesh_vertices).all().item<bool>());
  s->obs.landmarks.select(2, 2).zero_();  // no person anywhere: silhouettes only
  r = track_sequence(*s, o);
  EXPECT_TRUE(torch::isfinite(r.mesh_vertices).all().item<bool>());
}

TEST(Tracker, BadObservationsAreRefusedByName) {
  auto s = make_sequence();
  if (!s) GTEST_SKIP() << "assimp-testmodels not installed";
  TrackerOptions o = quick_options();
  o.iterations = 1;
  TrackingObservations wide = s->obs;
  wide.silhouettes = torch::zeros({s->obs.frames(), 80, 80});
  EXPECT_THROW(track(s->model, s->registration, s->binding, s->rest, s->model.data().faces, wide, nullptr, o), Error);
  TrackingObservations nan = s->obs;
  nan.landmarks = s->obs.landmarks.clone();
  nan.landmarks[2][5][0] = std::nanf("");
  EXPECT_THROW(track(s->model, s->registration, s->binding, s->rest, s->model.data().faces, nan, nullptr, o), Error);
  Binding other = s->binding;
  other.face.pop_back();
  EXPECT_THROW(track(s->model, s->registration, other, s->rest, s->model.data().faces, s->obs, nullptr, o), Error);
}

}  // namespace
}  // namespace atu::fit
