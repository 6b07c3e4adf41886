#include "atu/pipeline/tracking_stage.h"

#include <gtest/gtest.h>

#include "atu/body/default_body.h"
#include "atu/core/atomic_file.h"
#include "atu/core/error.h"
#include "atu/core/runtime.h"
#include "atu/core/testing.h"
#include "atu/io/npy.h"
#include "atu/render/shade.h"
#include "atu/vision/model_files.h"

namespace atu::pipeline {
namespace {
namespace fs = std::filesystem;

// The default body as the user's mesh, "registered" exactly (its own rest pose), and a video
// of it standing still: the stage runs end to end and writes its files.
struct Fixture {
  body::BodyModel model{body::default_body()};
  InputMesh input;
  LoadedRegistration registration;
  Fixture() {
    const geometry::TriangleMesh mesh{model.data().template_vertices, model.data().faces};
    input.path = "body.obj";
    input.mesh = mesh;
    input.normalization = geometry::compute_normalization(mesh, geometry::UpAxis::kPosY);
    input.normalized = {input.normalization.apply(mesh.vertices), mesh.faces};
    fit::Registration& r = registration.registration;
    r.betas = torch::zeros({model.num_shapes()});
    r.pose = torch::zeros({model.num_joints(), 3});
    Eigen::Matrix3f rot = input.normalization.rotation;
    r.global_rotation = torch::from_blob(rot.data(), {3, 3}).clone().t();
    const Eigen::Vector3f& o = input.normalization.offset;
    r.translation = torch::tensor({o.x(), o.y(), o.z()});
    r.scale = input.normalization.scale;
    r.body_vertices = input.normalized.vertices;
    registration.binding = fit::bind_mesh(input.normalized.vertices, mesh.faces, input.normalized.vertices, mesh.faces);
  }
};

TEST(TrackingStage, StillVideoTracksAndWritesItsFiles) {
  if (!fs::exists(vision::models_dir() / "pose_landmark_full.tflite")) GTEST_SKIP() << "BlazePose models not installed";
  configure_runtime();
  Fixture f;
  const render::Camera camera = conditioning_camera(f.input.normalized.vertices, 192, 320);
  const Image frame = render::render_shaded(f.input.normalized.vertices, f.input.normalized.faces, camera);
  const std::vector<Image> frames(4, frame);
  vision::BlazePose pose;
  TrackingStageOptions options;
  options.width = 192;
  options.height = 320;
  options.tracker.iterations = 20;
  options.tracker.log_every = 5;
  const TrackedVideo tracked = track_video(f.input, f.model, f.registration, frames, 30, pose, nullptr, options);
  EXPECT_GT(tracked.first_frame_iou, 0.9);
  EXPECT_EQ(tracked.observations.frames_without_person, 0);
  const fs::path dir = testing::fresh_temp_dir("tracking_stage") / "out";
  write_tracking(dir, f.input, f.model, tracked, true);
  for (const char* file : {"tracking.npz", "tracking.json", "view.json", "frames/frame_0003.ply"}) {
    EXPECT_TRUE(fs::exists(dir / file)) << file;
  }
  const io::NpzArchive npz = io::read_npz(dir / "tracking.npz");
  EXPECT_EQ(npz.at("pose").shape, (std::vector<int64_t>{4, f.model.num_joints(), 3}));
  // The divergence guard's measure, per frame, in the working size's pixels.
  const nlohmann::json report = nlohmann::json::parse(read_file(dir / "tracking.json", "test"));
  ASSERT_TRUE(report.contains("landmark_fit")) << report.dump().substr(0, 300);
  EXPECT_EQ(report["landmark_fit"]["per_frame_px"].size(), 4u);
  EXPECT_LT(report["landmark_fit"]["median_px"].get<double>(), 0.05 * 320);
  EXPECT_TRUE(report["landmark_fit"]["poorly_fit_frames"].empty());
  EXPECT_EQ(report["restarts"].get<int>(), 0);
  EXPECT_EQ(report["refits"].get<int>(), 0);
  // The per-frame refinement by default: as many iterations as the MLPs' fit, kept.
  EXPECT_EQ(report["refine_iterations"].get<int>(), 20);
  EXPECT_EQ(report["refine_iterations_rejected"].get<int>(), 0);
  // A still video stays (nearly) still, the 3D-landmark term on (the default): the mesh moves
  // by millimetres at most. Measured 0.045 after 20 steps with the term off (normalised units;
  // the bias the frame-0 calibration leaves) and 0.235 with it on while frame 0's bias was kept
  // in its targets: bounds regressions.
  EXPECT_LT((tracked.result.mesh_vertices[3] - tracked.result.mesh_vertices[0]).abs().max().item<double>(), 0.06);
}

TEST(TrackingStage, WrongVideosAreWarnedOrRefused) {
  if (!fs::exists(vision::models_dir() / "pose_landmark_full.tflite")) GTEST_SKIP() << "BlazePose models not installed";
  configure_runtime();
  Fixture f;
  vision::BlazePose pose;
  TrackingStageOptions options;
  options.width = 192;
  options.height = 320;
  options.tracker.iterations = 5;
  // Another aspect ratio than the conditioning camera: refused before any work.
  const std::vector<Image> square(2, Image(200, 200, 3, 255));
  EXPECT_THROW(track_video(f.input, f.model, f.registration, square, 30, pose, nullptr, options), Error);
  // No frames.
  EXPECT_THROW(track_video(f.input, f.model, f.registration, {}, 30, pose, nullptr, options), Error);
  // A blank video (no person, nothing like the mesh): low first-frame IoU, no NaN.
  const std::vector<Image> blank(3, Image(192, 320, 3, 255));
  const TrackedVideo t = track_video(f.input, f.model, f.registration, blank, 30, pose, nullptr, options);
  EXPECT_LT(t.first_frame_iou, 0.1);
  EXPECT_EQ(t.observations.frames_without_person, 3);
  EXPECT_TRUE(torch::isfinite(t.result.mesh_vertices).all().item<bool>());
  // A binding of another mesh.
  LoadedRegistration other = f.registration;
  other.binding.face.resize(10);
  EXPECT_THROW(track_video(f.input, f.model, other, blank, 30, pose, nullptr, options), Error);
}

}  // namespace
}  // namespace atu::pipeline
