#include "atu/body/makehuman.h"

#include <gtest/gtest.h>

#include "atu/body/body_model.h"
#include "atu/body/body_test_util.h"
#include "atu/body/joint_names.h"
#include "atu/core/error.h"
#include "atu/core/testing.h"
#include "atu/geometry/edge_topology.h"

namespace atu::body {
namespace {
namespace fs = std::filesystem;

fs::path assets() { return atu::testing::shared_data_dir() / "makehuman"; }

struct Imported {
  BodyModelData model;
  MakeHumanReport report;
};

const Imported& imported() {
  static const Imported result = [] {
    Imported r;
    MakeHumanOptions options;
    options.samples = 200;
    r.model = import_makehuman(assets(), options, &r.report);
    return r;
  }();
  return result;
}

TEST(MakeHuman, BodyMeshIsOneWatertightComponentWithoutHelpers) {
  ATU_REQUIRE_FILE(assets() / "3dobjs" / "base.obj");
  const BodyModelData& m = imported().model;
  EXPECT_EQ(m.num_vertices(), 13380);
  EXPECT_EQ(m.faces.rows(), 2 * 13378);
  const geometry::EdgeTopology topo = geometry::edge_topology(m.faces);
  EXPECT_TRUE(topo.watertight());
  EXPECT_EQ(geometry::connected_components(m.faces, m.num_vertices()), 1);
  const Eigen::AlignedBox3f box = geometry::bounding_box(m.template_vertices);
  EXPECT_GT(box.sizes().y(), 1.5f);  // metres
  EXPECT_LT(box.sizes().y(), 1.9f);
  EXPECT_NEAR(box.min().y(), 0.0f, 0.02f);
}

TEST(MakeHuman, WeightsJointsAndShapeSpace) {
  ATU_REQUIRE_FILE(assets() / "3dobjs" / "base.obj");
  const Imported& r = imported();
  const BodyModelData& m = r.model;
  EXPECT_EQ(m.num_joints(), 31);
  for (Eigen::Index v = 0; v < m.skinning_weights.rows(); ++v) ASSERT_NEAR(m.skinning_weights.row(v).sum(), 1.0f, 1e-4);
  EXPECT_EQ(std::count(m.smpl_joints.valid.begin(), m.smpl_joints.valid.end(), 1), kSmplJointCount);
  EXPECT_EQ(std::count(m.blazepose.valid.begin(), m.blazepose.valid.end(), 1), kBlazePoseLandmarkCount);
  EXPECT_GE(r.report.explained_variance, 0.95);
  EXPECT_LT(r.report.regressor_error_m, 0.005);
  EXPECT_GE(m.num_shapes(), 10);
  EXPECT_LE(m.num_shapes(), 16);
}

TEST(MakeHuman, BentLimbsDoNotInvertFaces) {
  ATU_REQUIRE_FILE(assets() / "3dobjs" / "base.obj");
  const BodyModel model(imported().model);
  const std::vector<int> limbs = testing::model_joints(
      model.data(), {"left_shoulder", "right_shoulder", "left_elbow", "right_elbow", "left_hip", "right_hip", "left_knee", "right_knee"});
  // Up to 86 degrees (at 97 degrees of knee flexion with the hip flexed, one face behind the
  // knee folds: measured, and left to the CMU-motion check of the mocap issue).
  for (float angle : {0.6f, 1.2f, 1.5f}) {
    EXPECT_EQ(testing::count_inverted_faces(model, testing::bent_limbs(model, angle), model.zero_betas(1), limbs), 0)
        << "angle " << angle;
  }
}

TEST(MakeHuman, MissingFilesAreNamed) {
  const auto dir = atu::testing::fresh_temp_dir("makehuman_bad");
  try {
    import_makehuman(dir);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("base.obj"), std::string::npos) << e.what();
  }
  EXPECT_THROW(import_makehuman(dir / "nope"), Error);
}

}  // namespace
}  // namespace atu::body
