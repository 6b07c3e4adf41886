#include "atu/body/retarget.h"

#include <gtest/gtest.h>

#include "atu/body/body_model.h"
#include "atu/body/body_test_util.h"
#include "atu/body/default_body.h"
#include "atu/body/joint_names.h"
#include "atu/body/makehuman.h"
#include "atu/body/pose_presets.h"
#include "atu/core/error.h"
#include "atu/core/testing.h"
#include "atu/io/bvh.h"

namespace atu::body {
namespace {

namespace fs = std::filesystem;

fs::path clip(const std::string& name) {
  if (name.rfind("131", 0) == 0) return atu::testing::shared_data_dir() / "mocap" / name;
  return atu::testing::assimp_models_dir() / "BVH" / name;
}

const BodyModelData& default_model() {
  static const BodyModelData m = default_body();
  return m;
}

const BodyModelData& makehuman() {
  static const BodyModelData m = makehuman_body_cached(atu::testing::shared_data_dir() / "makehuman");
  return m;
}

// Unit bone directions (parent -> child) of the SMPL skeleton, (23,3), for joints (24,3).
torch::Tensor bone_directions(const torch::Tensor& joints) {
  std::vector<torch::Tensor> dirs;
  for (int j = 1; j < kSmplJointCount; ++j) {
    const torch::Tensor d = joints[j] - joints[kSmplParents[j]];
    dirs.push_back(d / d.norm().clamp_min(1e-9));
  }
  return torch::stack(dirs);
}

// Largest angle (degrees) between corresponding bones of the limbs (hips to ankles,
// collars to wrists).
double worst_limb_angle(const torch::Tensor& a, const torch::Tensor& b) {
  const torch::Tensor cos = (bone_directions(a) * bone_directions(b)).sum(1).clamp(-1, 1);
  double worst = 0.0;
  for (const char* name : {"left_knee", "right_knee", "left_ankle", "right_ankle", "left_elbow", "right_elbow",
                           "left_wrist", "right_wrist", "left_shoulder", "right_shoulder"}) {
    const int j = smpl_joint_index(name);
    worst = std::max(worst, std::acos(cos[j - 1].item<double>()) * 180.0 / M_PI);
  }
  return worst;
}

TEST(Retarget, MapsEveryConventionOntoTheSmplJoints) {
  for (const char* name : {"01_01.bvh", "Boxing_Toes.bvh", "131_01.bvh"}) {
    ATU_REQUIRE_FILE(clip(name));
    const io::BvhMotion bvh = io::read_bvh(clip(name));
    RetargetReport report;
    const BodyMotion m = retarget_bvh(bvh, default_body(), {30.0, 0.0, 1.0}, &report);
    EXPECT_EQ(m.num_frames(), 30) << name;
    EXPECT_EQ(report.bvh_up, "+y") << name;
    // Boxing has no hand and one spine joint fewer; the rest maps.
    EXPECT_GE(report.mapping.size(), std::string(name) == "Boxing_Toes.bvh" ? 19u : 24u) << name;
    EXPECT_GT(report.metres_per_unit, 0.0);
  }
  const io::BvhMotion cmu = io::read_bvh(clip("01_01.bvh"));
  EXPECT_EQ(kSmplJointNames[bvh_joint_smpl_index(cmu, cmu.joint_index("LeftArm"))], std::string("left_shoulder"));
  EXPECT_EQ(kSmplJointNames[bvh_joint_smpl_index(cmu, cmu.joint_index("LeftShoulder"))], std::string("left_collar"));
}

TEST(Retarget, TPoseCalibrationFrameMatchesTheModelsTPose) {
  ATU_REQUIRE_FILE(clip("01_01.bvh"));
  const io::BvhMotion bvh = io::read_bvh(clip("01_01.bvh"));
  std::vector<const BodyModelData*> models = {&default_model()};
  if (fs::exists(atu::testing::shared_data_dir() / "makehuman" / "3dobjs" / "base.obj")) models.push_back(&makehuman());
  for (const BodyModelData* data : models) {
    const BodyModel model(*data);
    // Frame 0 of CMU clips is the actor's calibration T-pose.
    RetargetOptions options{120.0, 0.0, 0.0};
    options.drop_calibration_frame = false;
    const BodyMotion m = retarget_bvh(bvh, *data, options);
    const torch::Tensor retargeted = model.smpl_joints(model.forward(model.zero_betas(1), m.pose.slice(0, 0, 1)))[0];
    const MatX3f tpose = preset_pose(*data, "tpose");
    const torch::Tensor tpose_t = torch::from_blob(const_cast<float*>(tpose.data()), {1, data->num_joints(), 3}).clone();
    const torch::Tensor reference = model.smpl_joints(model.forward(model.zero_betas(1), tpose_t))[0];
    const double worst = worst_limb_angle(retargeted, reference);
    std::printf("%s: worst limb angle between CMU frame 0 and the model's T-pose: %.1f deg\n", data->name.c_str(), worst);
    EXPECT_LT(worst, 20.0) << data->name;
  }
}

TEST(Retarget, TrajectoriesAreContinuousAndFeetStayOnTheGround) {
  for (const char* name : {"01_01.bvh", "131_01.bvh", "Boxing_Toes.bvh"}) {
    ATU_REQUIRE_FILE(clip(name));
    const BodyModelData& data = default_model();
    const BodyModel model(data);
    const io::BvhMotion bvh = io::read_bvh(clip(name));
    EXPECT_EQ(starts_with_calibration_frame(bvh), std::string(name).rfind("01_", 0) == 0) << name;
    const BodyMotion m = retarget_bvh(bvh, data);
    const torch::Tensor joints = model.smpl_joints(pose_motion(model, m));  // (F,24,3)
    // No joint jumps between frames at 30 fps (a 360-degree flip would move a hand by metres).
    const double max_step = (joints.slice(0, 1) - joints.slice(0, 0, -1)).norm(2, 2).max().item<double>();
    // Axis-angle tracks have no 2 pi jumps.
    const double max_aa_step = (m.pose.slice(0, 1) - m.pose.slice(0, 0, -1)).norm(2, 2).max().item<double>();
    const double lowest = joints.select(2, 1).min().item<double>();
    const double rest_lowest = model.rest(model.zero_betas(1)).joints[0].select(1, 1).min().item<double>();
    std::printf("%s: %d frames, max joint step %.3f m/frame, max axis-angle step %.3f rad, lowest joint %.3f m "
                "(rest %.3f)\n",
                name, m.num_frames(), max_step, max_aa_step, lowest, rest_lowest);
    EXPECT_LT(max_step, 0.5) << name;  // 131_01 kicks: 0.33 m per frame at 30 fps
    EXPECT_LT(max_aa_step, 2.0) << name;  // a 2 pi wrap would be about 2 pi
    EXPECT_TRUE(torch::isfinite(joints).all().item<bool>());
  }
}

TEST(Retarget, RoundTripThroughBvhIsStable) {
  ATU_REQUIRE_FILE(clip("01_01.bvh"));
  std::vector<const BodyModelData*> models = {&default_model()};
  if (fs::exists(atu::testing::shared_data_dir() / "makehuman" / "3dobjs" / "base.obj")) models.push_back(&makehuman());
  for (const BodyModelData* data : models) {
    const BodyModel model(*data);
    const BodyMotion first = retarget_bvh(io::read_bvh(clip("01_01.bvh")), *data, {30.0, 2.0, 3.0});
    const io::BvhMotion exported = io::parse_bvh(io::format_bvh(motion_to_bvh(first, *data)), "exported");
    EXPECT_NEAR(exported.fps(), 30.0, 1e-3);
    RetargetReport report;
    const BodyMotion second = retarget_bvh(exported, *data, {30.0, 0.0, -1.0}, &report);
    ASSERT_EQ(second.num_frames(), first.num_frames());
    EXPECT_EQ(report.mapping.size(), static_cast<size_t>(data->num_joints())) << data->name;
    EXPECT_NEAR(report.metres_per_unit, 0.01, 1e-6);
    const torch::Tensor a = pose_motion(model, first).joints, b = pose_motion(model, second).joints;
    const double err = (a - b).norm(2, 2).max().item<double>();
    std::printf("%s: round trip max joint error %.2e m\n", data->name.c_str(), err);
    EXPECT_LT(err, 1e-3) << data->name;
  }
}

TEST(Retarget, CmuMotionsInvertNoFacesAtElbowsAndKnees) {
  std::vector<const BodyModelData*> models = {&default_model()};
  if (fs::exists(atu::testing::shared_data_dir() / "makehuman" / "3dobjs" / "base.obj")) models.push_back(&makehuman());
  for (const BodyModelData* data : models) {
    const BodyModel model(*data);
    const std::vector<int> limbs =
        testing::model_joints(*data, {"left_elbow", "right_elbow", "left_knee", "right_knee"});
    for (const char* name : {"01_01.bvh", "01_03.bvh", "131_01.bvh", "131_03.bvh", "Boxing_Toes.bvh"}) {
      if (!fs::exists(clip(name))) continue;
      const BodyMotion m = retarget_bvh(io::read_bvh(clip(name)), *data, {10.0, 0.0, -1.0});
      int worst = 0, worst_frame = 0;
      for (int f = 0; f < m.num_frames(); ++f) {
        const int n = testing::count_inverted_faces(model, m.pose.slice(0, f, f + 1), model.zero_betas(1), limbs);
        if (n > worst) {
          worst = n;
          worst_frame = f;
        }
      }
      std::printf("%s on %s: %d frames, most inverted faces at elbows/knees in one frame: %d (frame %d)\n", name,
                  data->name.c_str(), m.num_frames(), worst, worst_frame);
      // Linear blend skinning folds a few faces in the crease of a knee bent past ~110
      // degrees or an elbow past ~125; the bound keeps that from growing unnoticed.
      // Boxing_Toes (not CMU) crouches with knees at 157 degrees, past what LBS can fold.
      if (std::string(name) != "Boxing_Toes.bvh") {
        EXPECT_LE(worst, data->name == "default" ? 8 : 2) << name << " on " << data->name;
      }
    }
  }
}

TEST(Retarget, BadInputGetsClearErrors) {
  const std::string text =
      "HIERARCHY\nROOT Bone\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
      " JOINT Other\n {\n  OFFSET 0 1 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 1 0\n  }\n"
      " }\n}\nMOTION\nFrames: 1\nFrame Time: 0.01\n0 0 0 0 0 0 0 0 0\n";
  const io::BvhMotion bvh = io::parse_bvh(text, "names.bvh");
  try {
    retarget_bvh(bvh, default_body());
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kNoResult);
    EXPECT_NE(std::string(e.what()).find("names.bvh"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("left_hip"), std::string::npos);
  }
  ATU_REQUIRE_FILE(clip("01_01.bvh"));
  EXPECT_THROW(retarget_bvh(io::read_bvh(clip("01_01.bvh")), default_body(), {30.0, 1000.0, 1.0}), Error);
}

}  // namespace
}  // namespace atu::body
