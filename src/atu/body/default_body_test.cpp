#include "atu/body/default_body.h"

#include <gtest/gtest.h>

#include "atu/body/body_model.h"
#include "atu/body/body_test_util.h"
#include "atu/body/joint_names.h"
#include "atu/body/point_maps.h"
#include "atu/geometry/edge_topology.h"
#include "atu/geometry/self_intersection.h"

namespace atu::body {
namespace {

const BodyModelData& model_data() {
  static const BodyModelData data = build_default_body();
  return data;
}

TEST(DefaultBody, IsOneWatertightHumanSizedComponent) {
  const BodyModelData& m = model_data();
  EXPECT_GE(m.num_vertices(), 5000);
  EXPECT_LE(m.num_vertices(), 15000);
  const geometry::EdgeTopology topo = geometry::edge_topology(m.faces);
  EXPECT_TRUE(topo.watertight());
  EXPECT_TRUE(topo.consistently_oriented());
  EXPECT_EQ(geometry::connected_components(m.faces, m.num_vertices()), 1);
  const Eigen::AlignedBox3f box = geometry::bounding_box(m.template_vertices);
  EXPECT_NEAR(box.sizes().y(), 1.70f, 0.03f);   // stature
  EXPECT_NEAR(box.min().y(), 0.0f, 0.01f);      // feet on the ground
  EXPECT_NEAR(box.sizes().x(), 1.32f, 0.08f);   // A-pose: arms 45 degrees down
  EXPECT_LT(box.sizes().z(), 0.40f);
}

TEST(DefaultBody, HasNoSelfIntersectionInRestPose) {
  const BodyModelData& m = model_data();
  EXPECT_EQ(geometry::count_self_intersections(m.template_vertices, m.faces), 0);
}

TEST(DefaultBody, SkeletonIsSmplsAndJointsFollowShape) {
  const BodyModelData& m = model_data();
  ASSERT_EQ(m.num_joints(), kSmplJointCount);
  const MatX3f j = m.joint_regressor * m.template_vertices;
  auto y = [&](const char* name) { return j(smpl_joint_index(name), 1); };
  EXPECT_LT(y("left_ankle"), y("left_knee"));
  EXPECT_LT(y("left_knee"), y("left_hip"));
  EXPECT_LT(y("left_hip"), y("pelvis"));
  EXPECT_LT(y("pelvis"), y("spine1"));
  EXPECT_LT(y("spine3"), y("neck"));
  EXPECT_LT(y("neck"), y("head"));
  EXPECT_GT(j(smpl_joint_index("left_wrist"), 0), 0.4f);  // left is +X
  EXPECT_LT(j(smpl_joint_index("right_wrist"), 0), -0.4f);
  // Weights: rows sum to 1, at most 4 influences.
  for (Eigen::Index v = 0; v < m.skinning_weights.rows(); ++v) {
    ASSERT_NEAR(m.skinning_weights.row(v).sum(), 1.0f, 1e-4);
    ASSERT_LE((m.skinning_weights.row(v).array() > 0).count(), 4);
  }
  // Height: +2 units of the first shape direction make a visibly taller person.
  const BodyModel model(m);
  torch::Tensor betas = model.zero_betas(1);
  betas[0][0] = 2.0f;
  const torch::Tensor tall = model.rest(betas).vertices[0];
  const float height = (tall.select(1, 1).max() - tall.select(1, 1).min()).item<float>();
  EXPECT_NEAR(height, 1.70f * 1.09f, 0.03f);
  // Joints regressed on the tall shape stay inside the body: the head joint moves up too.
  const torch::Tensor tall_joints = model.rest(betas).joints[0];
  EXPECT_GT(tall_joints[smpl_joint_index("head")][1].item<float>(), y("head") + 0.1f);
}

TEST(DefaultBody, EveryLandmarkIsMappedAndWhereItBelongs) {
  const BodyModelData& m = model_data();
  EXPECT_EQ(std::count(m.smpl_joints.valid.begin(), m.smpl_joints.valid.end(), 1), kSmplJointCount);
  ASSERT_EQ(std::count(m.blazepose.valid.begin(), m.blazepose.valid.end(), 1), kBlazePoseLandmarkCount);
  const MatX3f p = rest_points(m, m.blazepose);
  const MatX3f j = m.joint_regressor * m.template_vertices;
  const Eigen::Vector3f head = j.row(smpl_joint_index("head")).transpose();
  EXPECT_GT(p(0, 2), head.z() + 0.08f);  // nose in front of the head
  EXPECT_GT(p(2, 0), p(5, 0));            // left eye at +X of the right eye
  EXPECT_GT(p(2, 1), p(0, 1));            // eyes above the nose
  EXPECT_GT(p(7, 0), p(2, 0));            // left ear outside the left eye
  EXPECT_LT(p(29, 2), p(31, 2));          // heel behind the toes
  EXPECT_LT(p(29, 1), 0.06f);
  EXPECT_GT(p(19, 0), j(smpl_joint_index("left_wrist"), 0));  // index finger beyond the wrist
}

TEST(DefaultBody, BentElbowsAndKneesDoNotInvertFaces) {
  const BodyModel model(model_data());
  const std::vector<int> limbs = testing::model_joints(
      model.data(), {"left_shoulder", "right_shoulder", "left_elbow", "right_elbow", "left_hip", "right_hip", "left_knee", "right_knee"});
  for (float angle : {0.6f, 1.2f, 1.7f}) {  // up to 97 degrees: walking, running, climbing stairs
    const torch::Tensor pose = testing::bent_limbs(model, angle);
    const int inverted = testing::count_inverted_faces(model, pose, model.zero_betas(1), limbs);
    EXPECT_EQ(inverted, 0) << "angle " << angle;
  }
}

TEST(DefaultBody, CacheRoundTripsThroughNpz) {
  const BodyModelData cached = default_body();
  EXPECT_EQ(cached.num_vertices(), model_data().num_vertices());
  EXPECT_EQ(cached.faces, model_data().faces);
}

}  // namespace
}  // namespace atu::body
