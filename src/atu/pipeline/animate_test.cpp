// atu animate end to end on the built-in default body with the mocap backend (small sizes,
// few iterations): every output, the exports read back, and the stage cache.
#include "atu/pipeline/animate.h"

#include <gtest/gtest.h>

#include "atu/body/body_motion.h"
#include "atu/body/default_body.h"
#include "atu/core/atomic_file.h"
#include "atu/core/error.h"
#include "atu/core/runtime.h"
#include "atu/core/testing.h"
#include "atu/io/bvh.h"
#include "atu/io/gltf_playback.h"
#include "atu/io/mesh_export.h"
#include "atu/io/npy.h"
#include "atu/io/video_io.h"
#include "atu/vision/model_files.h"

namespace atu::pipeline {
namespace {
namespace fs = std::filesystem;

bool have_models() {
  return fs::exists(vision::models_dir() / "pose_landmark_full.tflite") &&
         fs::exists(testing::assimp_models_dir() / "BVH" / "Boxing_Toes.bvh");
}

AnimateOptions small_run(const fs::path& dir) {
  const body::BodyModelData body = body::default_body();
  const fs::path mesh = dir / "body.ply";
  if (!fs::exists(mesh)) io::write_mesh(mesh, body.template_vertices, body.faces);
  AnimateOptions o;
  o.mesh = mesh;
  o.prompt = "boxing";
  o.output = dir / "work";
  o.width = 192;
  o.height = 320;
  o.duration_s = 0.4;  // 12 frames
  o.registration.views.views = 8;
  o.registration.registration.global_iterations = 60;
  o.registration.registration.pose_iterations = 120;
  o.registration.registration.surface_iterations = 120;
  o.tracking.width = 96;
  o.tracking.height = 160;
  o.tracking.tracker.iterations = 30;
  o.tracking.tracker.log_every = 10;
  return o;
}

std::string status_of(const AnimateResult& r, const std::string& stage) {
  for (const StageRun& s : r.stages) {
    if (s.name == stage) return s.status;
  }
  return "missing";
}

TEST(Animate, MocapRunWritesEveryOutputAndTheExportsPlayBackTheTrackedMeshes) {
  if (!have_models()) GTEST_SKIP() << "BlazePose models or Debian's BVH clips not installed";
  configure_runtime();
  const fs::path dir = testing::fresh_temp_dir("animate");
  AnimateOptions o = small_run(dir);
  const AnimateResult r = animate(o);
  for (const char* stage : {"prepare", "registration", "video", "tracking", "export"}) EXPECT_EQ(status_of(r, stage), "ran") << stage;
  const fs::path work = o.output;
  for (const char* f : {"first_frame.png", "prompt.txt", "camera.json", "manifest.json", "summary.json", "video/video.mp4",
                        "video/gt.npz", "registration/binding.npz", "tracking/tracking.npz", "animation.glb",
                        "animation_skinned.glb", "motion.npz", "motion.bvh", "preview.mp4", "evaluation.json"}) {
    EXPECT_TRUE(fs::exists(work / f)) << f;
  }
  ASSERT_TRUE(r.errors.has_value());
  EXPECT_TRUE(std::isfinite(r.errors->mpjpe));
  EXPECT_LT(r.errors->mpjpe, 0.3);  // metres; the video starts from the mesh's own pose

  const InputMesh input = load_input_mesh(o.mesh);
  const TrackedMotion motion = load_tracked_motion(work / "tracking");
  const int T = motion.frames();
  ASSERT_EQ(T, 12);
  const double height = 1.0 / input.normalization.scale;  // file units per body height

  const io::GltfPlayback morph(work / "animation.glb");
  EXPECT_EQ(morph.num_vertices(), input.mesh.vertices.rows());
  EXPECT_EQ(morph.num_faces(), input.mesh.faces.rows());
  ASSERT_EQ(static_cast<int>(morph.keyframe_times().size()), T);
  const io::GltfPlayback skinned(work / "animation_skinned.glb");
  EXPECT_EQ(skinned.num_joints(), 24);
  ASSERT_EQ(static_cast<int>(skinned.keyframe_times().size()), T);
  double worst_skin = 0;
  for (int k = 0; k < T; ++k) {
    EXPECT_NEAR(morph.keyframe_times()[k], k / o.fps, 1e-5);
    const torch::Tensor v = motion.mesh_vertices[k].contiguous();
    const MatX3f tracked = input.normalization.invert(Eigen::Map<const MatX3f>(v.data_ptr<float>(), v.size(0), 3));
    EXPECT_LT((morph.positions(k) - tracked).cwiseAbs().maxCoeff() / height, 1e-5) << "frame " << k;
    worst_skin = std::max<double>(worst_skin, (skinned.positions(k) - tracked).rowwise().norm().mean() / height);
  }
  EXPECT_LT(worst_skin, 0.01);  // mean skinning error below 1% of the body height in every frame

  const io::NpzArchive npz = io::read_npz(work / "motion.npz");
  EXPECT_EQ(npz.at("poses").shape, (std::vector<int64_t>{T, 72}));
  EXPECT_EQ(npz.at("trans").shape, (std::vector<int64_t>{T, 3}));
  EXPECT_NEAR(npz.at("mocap_framerate").values<double>()[0], 30.0, 1e-9);
  EXPECT_EQ(body::load_motion_npz(work / "motion.npz").num_frames(), T);
  EXPECT_EQ(io::read_bvh(work / "motion.bvh").num_frames(), T);
  io::VideoReader preview(work / "preview.mp4");
  EXPECT_EQ(preview.info().width, 3 * 96);
  EXPECT_EQ(io::read_video(work / "preview.mp4").frames.size(), static_cast<size_t>(T));

  // The same command again: nothing runs. A changed tracker setting re-runs tracking and export only.
  const auto glb_time = fs::last_write_time(work / "animation.glb");
  const AnimateResult again = animate(o);
  for (const char* stage : {"prepare", "registration", "video", "tracking", "export"}) EXPECT_EQ(status_of(again, stage), "skipped") << stage;
  EXPECT_EQ(fs::last_write_time(work / "animation.glb"), glb_time);
  ASSERT_TRUE(again.errors.has_value());
  EXPECT_DOUBLE_EQ(again.errors->mpjpe, r.errors->mpjpe);
  o.tracking.tracker.iterations = 10;
  const AnimateResult changed = animate(o);
  EXPECT_EQ(status_of(changed, "video"), "skipped");
  EXPECT_EQ(status_of(changed, "registration"), "skipped");
  EXPECT_EQ(status_of(changed, "tracking"), "ran");
  EXPECT_EQ(status_of(changed, "export"), "ran");
  o.from = "export";
  const AnimateResult from = animate(o);
  EXPECT_EQ(status_of(from, "tracking"), "skipped");
  EXPECT_EQ(status_of(from, "export"), "ran");
  // BlazePose's mirrored reading changes the landmarks: tracking and export run again, the video not.
  o.from.clear();
  o.tracking.landmark_mirror = true;
  const AnimateResult mirrored = animate(o);
  EXPECT_EQ(status_of(mirrored, "video"), "skipped");
  EXPECT_EQ(status_of(mirrored, "tracking"), "ran");
  EXPECT_EQ(status_of(mirrored, "export"), "ran");
  ASSERT_TRUE(mirrored.errors.has_value());
  EXPECT_TRUE(std::isfinite(mirrored.errors->mpjpe));
  o.from = "nonsense";
  EXPECT_THROW(animate(o), Error);
}

TEST(Animate, BadInputFailsBeforeOrAtItsStageAndKeepsEarlierOutputs) {
  if (!have_models()) GTEST_SKIP() << "BlazePose models or Debian's BVH clips not installed";
  configure_runtime();
  const fs::path dir = testing::fresh_temp_dir("animate_bad");
  AnimateOptions o = small_run(dir);
  write_file_atomic(dir / "a_file", "x", "test");
  o.output = dir / "a_file";
  EXPECT_THROW(animate(o), Error);
  o.output = dir / "work";
  o.backend = "teleport";
  EXPECT_THROW(animate(o), Error);
  o.backend = "video";
  o.video = dir / "missing.mp4";
  EXPECT_THROW(animate(o), Error);
  // A folder without frames: prepare and registration finish, the video stage fails.
  fs::create_directories(dir / "no_frames");
  o.video = dir / "no_frames";
  EXPECT_THROW(animate(o), Error);
  EXPECT_TRUE(fs::exists(o.output / "first_frame.png"));
  EXPECT_TRUE(fs::exists(o.output / "registration" / "binding.npz"));
  EXPECT_FALSE(fs::exists(o.output / "video" / "video.mp4"));
  // The command backend with a program that does not exist: the same, and a re-run skips what was done.
  o.backend = "command";
  o.command = "atu-no-such-model --out {out}";
  try {
    animate(o);
    ADD_FAILURE() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("could not be run"), std::string::npos) << e.what();
  }
  const nlohmann::json manifest = nlohmann::json::parse(read_file(o.output / "manifest.json", "test"));
  EXPECT_TRUE(manifest["stages"].contains("registration"));
  EXPECT_FALSE(manifest["stages"].contains("video"));
}

}  // namespace
}  // namespace atu::pipeline
