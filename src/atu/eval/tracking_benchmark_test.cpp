#include "atu/eval/tracking_benchmark.h"

#include <cmath>

#include <gtest/gtest.h>

#include "atu/body/model_spec.h"
#include "atu/core/error.h"
#include "atu/core/testing.h"
#include "atu/fit/tracking_observations.h"
#include "atu/fit/world_landmark_targets.h"
#include "atu/render/project.h"
#include "atu/vision/model_files.h"

namespace atu::eval {
namespace {

namespace fs = std::filesystem;

// Per frame, how far (degrees) the observed hip line's heading is from the truth's, and
// whether the frame says anything (hips seen, hip line mostly horizontal).
struct HeadingErrors {
  std::vector<double> degrees;
  std::vector<bool> counted;
};

HeadingErrors hip_heading_errors(const fit::TrackingObservations& obs, const TrackingVideo& video) {
  const torch::Tensor cam_from_world = render::cam_from_world_rotations({video.reference.camera}, 1, torch::kFloat32)[0];
  const torch::Tensor truth = torch::matmul(video.gt_landmarks, cam_from_world.t());  // camera axes
  const auto heading = [](const torch::Tensor& points, int t) {
    const torch::Tensor v = points[t][23] - points[t][24];
    return std::atan2(v[2].item<double>(), v[0].item<double>());
  };
  HeadingErrors e;
  for (int t = 0; t < obs.frames(); ++t) {
    const torch::Tensor v = obs.world_landmarks[t][23] - obs.world_landmarks[t][24];
    const double horizontal = std::hypot(v[0].item<double>(), v[2].item<double>()) / std::max(1e-9, v.norm().item<double>());
    const bool seen = obs.landmarks[t][23][2].item<float>() > 0 && obs.landmarks[t][24][2].item<float>() > 0;
    e.counted.push_back(seen && horizontal > 0.7);
    e.degrees.push_back(std::abs(std::remainder(heading(obs.world_landmarks, t) - heading(truth, t), 2 * M_PI)) * 180 / M_PI);
  }
  return e;
}

// A misspelt method is refused before any sequence is rendered, registered or tracked: here
// before the missing clip is even looked for.
TEST(TrackingBenchmark, AnUnknownMethodIsRefusedBeforeAnyWork) {
  if (!fs::exists(vision::models_dir() / "pose_landmark_full.tflite")) GTEST_SKIP() << "BlazePose models not installed (run ./setup.sh)";
  TrackingSequence seq;
  seq.name = "nowhere";
  seq.clip = "no/such/clip.bvh";
  TrackingBenchmarkOptions options;
  options.methods = {"atu", "atu,per_frame"};
  vision::BlazePose pose;
  try {
    run_tracking_benchmark({seq}, pose, options);
    FAIL() << "an unknown method was accepted";
  } catch (const atu::Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kBadValue) << e.what();
    EXPECT_NE(e.message().find("unknown method 'atu,per_frame'"), std::string::npos) << e.what();
    EXPECT_NE(e.message().find("not commas"), std::string::npos) << e.what();
  }
}

// The still-feet term is a difference between frames: the per-frame baselines and no_temporal go
// without it even when atu's options turn it on, the other ablations keep it.
TEST(TrackingBenchmark, TheStillFeetTermIsTemporalAndOnlyItsAblationAndTheFrameByFrameMethodsDropIt) {
  fit::TrackerOptions atu;
  atu.still_feet_weight = 10;
  for (const char* method : {"per_frame", "per_frame_smoothed", "no_temporal", "no_still_feet"}) {
    EXPECT_EQ(method_options(method, atu).still_feet_weight, 0.0) << method;
  }
  for (const char* method : {"atu", "opt_parameters", "no_bending", "no_leg_depth"}) {
    EXPECT_EQ(method_options(method, atu).still_feet_weight, 10.0) << method;
  }
}

// The methods with per-frame parameters take their own iteration count when one is given; the
// MLP methods keep the tracker's.
TEST(TrackingBenchmark, OnlyTheMethodsWithPerFrameParametersTakeThePerFrameIterations) {
  fit::TrackerOptions atu;
  atu.iterations = 2400;
  for (const char* method : {"per_frame", "per_frame_smoothed", "opt_parameters"}) {
    EXPECT_EQ(method_options(method, atu, 6400).iterations, 6400) << method;
    EXPECT_EQ(method_options(method, atu, 0).iterations, 2400) << method;
  }
  for (const char* method : {"atu", "no_temporal", "no_bending", "no_warmup"}) {
    EXPECT_EQ(method_options(method, atu, 6400).iterations, 2400) << method;
  }
}

// The limbs' landmark offsets are a data term's calibration: only their ablation holds them fixed;
// the baselines keep them, so they are compared with atu on the same landmarks.
TEST(TrackingBenchmark, OnlyTheLimbBiasAblationHoldsTheLimbsOffsetsFixed) {
  const fit::TrackerOptions atu;
  EXPECT_TRUE(atu.landmark_bias_follows_limbs);
  EXPECT_FALSE(method_options("no_limb_bias", atu).landmark_bias_follows_limbs);
  EXPECT_TRUE(method_options("no_limb_bias", atu).calibrate_landmarks);
  for (const char* method : {"atu", "per_frame", "per_frame_smoothed", "no_temporal", "opt_parameters", "no_leg_depth"}) {
    EXPECT_TRUE(method_options(method, atu).landmark_bias_follows_limbs) << method;
  }
}

// The benchmark's MakeHuman walk, which BlazePose reads mirrored for a dozen frames before
// the walker turns away from the camera: the repair must give those frames back their labels.
TEST(TrackingBenchmark, MakeHumanWalkIsNotReadMirroredBeforeItsTurn) {
  if (!fs::exists(vision::models_dir() / "pose_landmark_full.tflite")) GTEST_SKIP() << "BlazePose models not installed (run ./setup.sh)";
  TrackingBenchmarkOptions options;
  options.shared_dir = atu::testing::shared_data_dir();
  options.debian_models_dir = atu::testing::assimp_models_dir();
  ATU_REQUIRE_FILE(options.shared_dir / "makehuman");
  ATU_REQUIRE_FILE(options.debian_models_dir / "BVH" / "01_01.bvh");
  TrackingSequence walk;
  for (const TrackingSequence& s : parse_tracking_sequences(default_tracking_sequences_json(), "default"))
    if (s.name == "walk_makehuman") walk = s;
  ASSERT_EQ(walk.name, "walk_makehuman");
  const body::BodyModel model(body::load_body_model("makehuman:" + (options.shared_dir / "makehuman").string()));
  const TrackingVideo video = make_tracking_video(model, walk, options);
  vision::BlazePose pose;
  const auto observe = [&](bool repair, fit::ObservationReport& report) {
    fit::ObservationOptions o;
    o.repair_mirrored = repair;
    return hip_heading_errors(fit::make_tracking_observations(video.frames, walk.fps, video.reference.camera, pose, o, &report), video);
  };
  fit::ObservationReport as_read_report, repaired_report;
  const HeadingErrors as_read = observe(false, as_read_report);
  const HeadingErrors repaired = observe(true, repaired_report);
  EXPECT_TRUE(as_read_report.mirrored.empty());
  int mirrored_as_read = 0, counted = 0;
  double worst = 0, sum_as_read = 0, sum_repaired = 0;
  for (size_t t = 0; t < repaired.degrees.size(); ++t) {
    if (!repaired.counted[t]) continue;
    ++counted;
    mirrored_as_read += as_read.degrees[t] > 120;
    worst = std::max(worst, repaired.degrees[t]);
    sum_as_read += as_read.degrees[t], sum_repaired += repaired.degrees[t];
  }
  std::printf("%d frames counted; %d read mirrored as read (> 120 deg off), %zu relabelled; hip heading error mean %.1f deg "
              "as read, %.1f repaired, worst after repair %.1f\n",
              counted, mirrored_as_read, repaired_report.mirrored.size(), sum_as_read / counted, sum_repaired / counted, worst);
  EXPECT_GT(counted, 100);
  EXPECT_GE(mirrored_as_read, 5) << "BlazePose no longer reads this walk mirrored: the test has lost its case";
  EXPECT_GE(static_cast<int>(repaired_report.mirrored.size()), mirrored_as_read);
  EXPECT_LT(worst, 45);
  EXPECT_LT(sum_repaired, 0.8 * sum_as_read);
}

// BlazePose's 3D toes lie behind the truth on the default body's walk, at frame 0 and after it:
// keeping frame 0's depth difference of the legs' points (fit/world_landmark_targets.h) brings
// the toes' targets nearer the truth than letting it fade does.
TEST(TrackingBenchmark, TheLegsKeptDepthCorrectionBringsTheWalksToesNearerTheTruth) {
  if (!fs::exists(vision::models_dir() / "pose_landmark_full.tflite")) GTEST_SKIP() << "BlazePose models not installed (run ./setup.sh)";
  TrackingBenchmarkOptions options;
  options.debian_models_dir = atu::testing::assimp_models_dir();
  ATU_REQUIRE_FILE(options.debian_models_dir / "BVH" / "01_01.bvh");
  TrackingSequence walk;
  for (const TrackingSequence& s : parse_tracking_sequences(default_tracking_sequences_json(), "default"))
    if (s.name == "walk_default") walk = s;
  ASSERT_EQ(walk.name, "walk_default");
  const body::BodyModel model(body::load_body_model("default"));
  const TrackingVideo video = make_tracking_video(model, walk, options);
  vision::BlazePose pose;
  const fit::TrackingObservations obs =
      fit::make_tracking_observations(video.frames, walk.fps, video.reference.camera, pose, fit::ObservationOptions{});
  const torch::Tensor cam_from_world = render::cam_from_world_rotations({video.reference.camera}, 1, torch::kFloat32)[0];
  torch::Tensor truth = torch::matmul(video.gt_landmarks, cam_from_world.t());  // (T,33,3) camera axes
  truth = truth - 0.5 * (truth.select(1, 23) + truth.select(1, 24)).unsqueeze(1);
  const torch::Tensor seen = obs.landmarks.select(2, 2);
  const auto depth_error = [&](bool keep, int64_t first, int64_t end) {  // mean |depth error| over frames 1.., points [first, end)
    const fit::WorldLandmarkTargets t = fit::make_world_landmark_targets(obs.world_landmarks, seen, truth[0], 0.05, keep, 9);
    EXPECT_TRUE(t.points.defined());
    return (t.points - truth).slice(0, 1).slice(1, first, end).select(2, 2).abs().mean().item<double>();
  };
  const double toes_faded = depth_error(false, 31, 33), toes_kept = depth_error(true, 31, 33);
  const double legs_faded = depth_error(false, 25, 33), legs_kept = depth_error(true, 25, 33);
  std::printf("mean |depth error| after frame 0, body units: toes %.4f faded, %.4f kept; knees to toes %.4f faded, %.4f kept\n",
              toes_faded, toes_kept, legs_faded, legs_kept);
  EXPECT_LT(toes_kept, 0.8 * toes_faded);
  EXPECT_LT(legs_kept, legs_faded);
}

}  // namespace
}  // namespace atu::eval
