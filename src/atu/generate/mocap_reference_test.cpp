#include "atu/generate/mocap_reference.h"

#include <gtest/gtest.h>

#include "atu/body/default_body.h"
#include "atu/body/joint_names.h"
#include "atu/body/retarget.h"
#include "atu/core/atomic_file.h"
#include "atu/core/error.h"
#include "atu/core/testing.h"
#include "atu/generate/prompt.h"
#include "atu/io/bvh.h"
#include "atu/io/image_io.h"
#include "atu/io/npy.h"
#include "atu/io/video_io.h"

namespace atu::generate {
namespace {

namespace fs = std::filesystem;

fs::path clip_01_01() { return atu::testing::assimp_models_dir() / "BVH" / "01_01.bvh"; }

const body::BodyModel& model() {
  static const body::BodyModel m(body::default_body());
  return m;
}

// Pixels that are not the white background.
int foreground_pixels(const Image& rgb) {
  int n = 0;
  for (size_t i = 0; i < rgb.pixels.size(); i += 3) {
    if (rgb.pixels[i] < 235 || rgb.pixels[i + 1] < 235 || rgb.pixels[i + 2] < 235) ++n;
  }
  return n;
}

TEST(MocapReference, FiveSecondVideoOfTheDefaultBodyDoing0101) {
  ATU_REQUIRE_FILE(clip_01_01());
  const body::BodyMotion clip = body::retarget_bvh(io::read_bvh(clip_01_01()), model().data(), {30.0, 0.0, 5.0});
  ASSERT_EQ(clip.num_frames(), 150);
  const MocapReference ref = plan_mocap_reference(model(), clip);
  const fs::path dir = atu::testing::fresh_temp_dir("mocap_reference");
  write_mocap_reference(model(), ref, dir / "video.mp4", dir / "gt.npz");

  io::VideoReader reader(dir / "video.mp4");
  EXPECT_EQ(reader.info().width, 768);
  EXPECT_EQ(reader.info().height, 1280);
  EXPECT_NEAR(reader.info().fps, 30.0, 1e-6);
  const Image conditioning = render_conditioning(model(), ref);
  Image frame;
  int frames = 0, smallest = 1 << 30, largest = 0;
  while (reader.read(frame)) {
    const int fg = foreground_pixels(frame);
    smallest = std::min(smallest, fg);
    largest = std::max(largest, fg);
    if (frames == 0) {
      EXPECT_LT(io::mean_absolute_difference(frame, conditioning), 1.5);  // H.264 noise only
    }
    ++frames;
  }
  EXPECT_EQ(frames, 150);
  std::printf("silhouette pixels per frame: %d to %d of %d\n", smallest, largest, 768 * 1280);
  EXPECT_GT(smallest, 768 * 1280 / 50);  // the body is in every frame
  EXPECT_LT(largest, 768 * 1280 / 3);

  const io::NpzArchive gt = io::read_npz(dir / "gt.npz");
  EXPECT_EQ(gt.at("vertices").shape, (std::vector<int64_t>{150, model().num_vertices(), 3}));
  EXPECT_EQ(gt.at("smpl_joints").shape, (std::vector<int64_t>{150, 24, 3}));
  EXPECT_EQ(gt.at("pose").shape, (std::vector<int64_t>{150, model().num_joints(), 3}));
  EXPECT_EQ(gt.at("image_size").values<int32_t>(), (std::vector<int32_t>{768, 1280}));
  EXPECT_EQ(gt.at("fps").values<double>()[0], 30.0);
  // Frame 0 is the rest pose; the projected pelvis of the ground truth lies on the body.
  const std::vector<float> joints = gt.at("smpl_joints").values<float>();
  const MatX3f rest = model().data().joint_regressor * model().data().template_vertices;
  EXPECT_NEAR(joints[0], rest(0, 0), 1e-5);
  EXPECT_NEAR(joints[1], rest(0, 1), 1e-5);
  const float scale = gt.at("normalization_scale").values<float>()[0];
  const std::vector<float> offset = gt.at("normalization_offset").values<float>();
  const Eigen::Vector3f pelvis = scale * rest.row(0).transpose() + Eigen::Vector3f(offset[0], offset[1], offset[2]);
  const Eigen::Vector2f px = ref.camera.project(ref.camera.to_camera(pelvis));
  const uint8_t* c = conditioning.at(static_cast<int>(px.x()), static_cast<int>(px.y()));
  EXPECT_LT(c[0], 235);
}

TEST(MocapReference, SameArgumentsGiveTheSameGroundTruthAndFrames) {
  ATU_REQUIRE_FILE(clip_01_01());
  const body::BodyMotion clip = body::retarget_bvh(io::read_bvh(clip_01_01()), model().data(), {30.0, 1.0, 0.4});
  MocapReferenceOptions options;
  options.camera.width = 192;
  options.camera.height = 320;
  const fs::path dir = atu::testing::fresh_temp_dir("mocap_determinism");
  for (const char* name : {"a", "b"}) {
    const MocapReference ref = plan_mocap_reference(model(), clip, options);
    write_mocap_reference(model(), ref, dir / (std::string(name) + ".mp4"), dir / (std::string(name) + ".npz"));
  }
  EXPECT_TRUE(read_file(dir / "a.npz", "test") == read_file(dir / "b.npz", "test")) << "ground truths differ";
  // The frames: the same. (The H.264 bytes are identical on an idle machine but were seen to
  // differ when other tests ran beside this one, with the decoded frames still equal.)
  const io::Video a = io::read_video(dir / "a.mp4"), b = io::read_video(dir / "b.mp4");
  ASSERT_EQ(a.frames.size(), b.frames.size());
  for (size_t k = 0; k < a.frames.size(); ++k) {
    EXPECT_LT(io::mean_absolute_difference(a.frames[k], b.frames[k]), 0.5) << "frame " << k;
  }
}

TEST(MocapReference, StartsFromRestFacesTheCameraAndStaysInFrame) {
  ATU_REQUIRE_FILE(clip_01_01());
  const body::BodyMotion clip = body::retarget_bvh(io::read_bvh(clip_01_01()), model().data(), {30.0, 0.0, -1.0});
  const MocapReference ref = plan_mocap_reference(model(), clip);
  EXPECT_EQ(ref.motion.pose[0].abs().max().item<float>(), 0.0f);
  EXPECT_TRUE(torch::allclose(ref.motion.global_rotation[0], torch::eye(3), 1e-6, 1e-6));
  const body::BodyOutput out = body::pose_motion(model(), ref.motion, 15, 16);
  const torch::Tensor j = model().smpl_joints(out)[0];
  const torch::Tensor left = j[body::smpl_joint_index("left_hip")] - j[body::smpl_joint_index("right_hip")];
  EXPECT_GT(left[0].item<float>(), 0.8f * left.norm().item<float>());  // still facing +Z after the blend
  // The whole clip (23 s of jumping around) keeps the pelvis within the squashed radius.
  const torch::Tensor pelvis = body::pose_motion(model(), ref.motion).joints.select(1, 0);
  const torch::Tensor drift = (pelvis - pelvis[0]).index({torch::indexing::Slice(), torch::tensor({0, 2})}).norm(2, 1);
  EXPECT_LT(drift.max().item<float>() * ref.normalization.scale, 0.12f + 1e-4f);
}

TEST(Prompt, WrapsTheActionInThePapersTemplate) {
  const std::string p = full_prompt("  dancing K-pop. ");
  EXPECT_EQ(p.rfind("An award winning documentary about a person dancing K-pop.\nEnergetically dancing K-pop.\n", 0), 0u);
  EXPECT_NE(p.find("Fixed camera. No zoom in."), std::string::npos);
  EXPECT_THROW(full_prompt("   "), Error);
}

}  // namespace
}  // namespace atu::generate
