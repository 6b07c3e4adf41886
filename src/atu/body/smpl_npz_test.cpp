// SMPL-family .npz files as the official conversions lay them out, written by the test (the
// real files are licence-restricted).
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <numeric>

#include "atu/body/body_model.h"
#include "atu/body/joint_names.h"
#include "atu/body/model_spec.h"
#include "atu/body/point_maps.h"
#include "atu/body/test_models.h"
#include "atu/core/error.h"
#include "atu/core/testing.h"
#include "atu/io/npy.h"

namespace atu::body {
namespace {
namespace fs = std::filesystem;

// A 24-joint model in SMPL's joint order (a chain is enough to test the file layout).
BodyModelData smpl_like() {
  BodyModelData m = testing::chain_model(24, 10, true, 3);
  m.parents.assign(kSmplParents.begin(), kSmplParents.end());
  m.joint_names.assign(kSmplJointNames.begin(), kSmplJointNames.end());
  return m;
}

std::string load_error(const fs::path& path) {
  try {
    load_body_model("smpl:" + path.string());
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(SmplNpz, OfficialLayoutsLoadAndPoseLikeTheOriginal) {
  const auto dir = atu::testing::fresh_temp_dir("smpl_npz");
  const BodyModelData original = smpl_like();
  for (bool fortran : {false, true}) {
    const fs::path path = dir / (fortran ? "smpl_fortran.npz" : "smpl_c.npz");
    testing::write_smpl_npz(path, original, fortran);
    const BodyModelData loaded = load_body_model("smpl:" + path.string());
    EXPECT_EQ(loaded.num_vertices(), original.num_vertices());
    EXPECT_EQ(loaded.parents, original.parents);
    EXPECT_EQ(loaded.joint_names[16], "left_shoulder");
    EXPECT_EQ(loaded.smpl_joints.size(), kSmplJointCount);
    EXPECT_EQ(std::count(loaded.smpl_joints.valid.begin(), loaded.smpl_joints.valid.end(), 1), kSmplJointCount);
    EXPECT_EQ(loaded.blazepose.size(), kBlazePoseLandmarkCount);
    const BodyModel a(original), b(loaded);
    torch::manual_seed(4);
    const torch::Tensor betas = torch::randn({2, 10}), pose = torch::randn({2, 24, 3}) * 0.3;
    EXPECT_TRUE(torch::allclose(a.forward(betas, pose).vertices, b.forward(betas, pose).vertices, 1e-5, 1e-5)) << fortran;
  }
}

TEST(SmplNpz, SmplHAndSmplXJointCountsGetTheirNames) {
  const auto dir = atu::testing::fresh_temp_dir("smplh_npz");
  for (int joints : {52, 55}) {
    BodyModelData m = testing::chain_model(joints, 4, false, 5);
    m.parents.assign(kSmplParents.begin(), kSmplParents.begin() + 22);
    for (int j = 22; j < joints; ++j) m.parents.push_back(j < 22 + (joints - 22) / 2 ? 20 : 21);
    m.pose_correctives = MatXf::Zero(3 * m.num_vertices(), 9 * (joints - 1));
    const fs::path path = dir / ("m" + std::to_string(joints) + ".npz");
    testing::write_smpl_npz(path, m, false);
    const BodyModelData loaded = load_body_model("smpl:" + path.string());
    EXPECT_EQ(loaded.num_joints(), joints);
    EXPECT_EQ(loaded.joint_names[21], "right_wrist");
    EXPECT_EQ(loaded.joint_names[joints == 52 ? 22 : 25], "left_index1");
    // left_hand stands in as the middle finger's base.
    const int k = smpl_joint_index("left_hand");
    ASSERT_TRUE(loaded.smpl_joints.valid[k]);
    EXPECT_EQ(loaded.smpl_joints.from_joints(k, loaded.joint_index("left_middle1")), 1.0f);
  }
}

TEST(SmplNpz, AtuLayoutRoundTrips) {
  const auto dir = atu::testing::fresh_temp_dir("body_npz_roundtrip");
  BodyModelData m = smpl_like();
  m.smpl_joints = smpl_joint_map_by_name(m);
  m.blazepose = derive_blazepose_map(m);
  m.shape_names = {"a", "b", "c", "d", "e", "f", "g", "h", "i", "j"};
  save_body_npz(dir / "m.npz", m);
  const BodyModelData back = load_body_npz(dir / "m.npz");
  EXPECT_EQ(back.name, m.name);
  EXPECT_EQ(back.shape_names, m.shape_names);
  EXPECT_EQ(back.template_vertices, m.template_vertices);
  EXPECT_EQ(back.blazepose.from_vertices, m.blazepose.from_vertices);
  EXPECT_EQ(back.pose_correctives, m.pose_correctives);
}

TEST(SmplNpz, BadFilesNameTheKey) {
  const auto dir = atu::testing::fresh_temp_dir("smpl_bad");
  const BodyModelData m = smpl_like();
  testing::write_smpl_npz(dir / "no_weights.npz", m, false, "weights");
  EXPECT_NE(load_error(dir / "no_weights.npz").find("'weights'"), std::string::npos) << load_error(dir / "no_weights.npz");
  testing::write_smpl_npz(dir / "nan.npz", m, false, "", /*nan=*/true);
  EXPECT_NE(load_error(dir / "nan.npz").find("NaN"), std::string::npos) << load_error(dir / "nan.npz");
  testing::write_smpl_npz(dir / "shape.npz", m, true, "", false, /*bad_shape=*/true);
  EXPECT_NE(load_error(dir / "shape.npz").find("v_template"), std::string::npos) << load_error(dir / "shape.npz");
  EXPECT_NE(load_error(dir / "missing.npz").find("missing.npz"), std::string::npos);
  EXPECT_THROW(load_body_model("smpl:"), Error);
  EXPECT_THROW(load_body_model("nonsense-model"), Error);
}

}  // namespace
}  // namespace atu::body
