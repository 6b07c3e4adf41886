#include "atu/body/pose_limits.h"

#include <gtest/gtest.h>

#include "atu/body/body_model.h"
#include "atu/body/body_test_util.h"
#include "atu/body/default_body.h"
#include "atu/body/point_maps.h"

namespace atu::body {
namespace {

TEST(PoseLimits, NaturalBendsAreFreeAndHyperextensionIsPenalised) {
  const BodyModelData data = default_body();
  const BodyModel model(data);
  const PoseLimits limits = make_pose_limits(data);
  ASSERT_EQ(limits.hinge_joints.size(), 4u);
  // testing::bent_limbs bends elbows forward and knees back by the given angle.
  const torch::Tensor bent = testing::bent_limbs(model, 1.2f);
  const torch::Tensor flexion = hinge_flexion(limits, bent);
  EXPECT_TRUE(torch::allclose(flexion, torch::full({1, 4}, 1.2f), 1e-4, 1e-4)) << flexion;
  EXPECT_NEAR(extreme_bending_loss(limits, model.zero_pose(1)).item<float>(), 0.0f, 1e-6);
  const float natural = extreme_bending_loss(limits, bent).item<float>();
  const float backwards = extreme_bending_loss(limits, -bent).item<float>();
  EXPECT_EQ(natural, 0.0f);  // bending the right way costs nothing, so the term never pulls a hinge
  EXPECT_NEAR(backwards, 4.0f * (std::exp(1.2f) - 1.0f - 1.2f), 1e-2);  // hips are not hinges
  // A natural bend has no gradient at all: the term does not pull it towards more flexion.
  torch::Tensor forward = bent.clone().requires_grad_(true);
  extreme_bending_loss(limits, forward).sum().backward();
  EXPECT_EQ(forward.grad().abs().max().item<float>(), 0.0f);
  // The gradient of a hyperextended knee points back towards flexion.
  torch::Tensor pose = (-bent).clone().requires_grad_(true);
  extreme_bending_loss(limits, pose).sum().backward();
  const int knee = limits.hinge_joints[2];
  const torch::Tensor axis = limits.hinge_axes[2];
  EXPECT_LT((pose.grad()[0][knee] * axis).sum().item<float>(), 0.0f);  // descent increases flexion
}

TEST(PoseLimits, JointLimitsOnlyCatchImpossibleRotations) {
  const BodyModelData data = default_body();
  const BodyModel model(data);
  const PoseLimits limits = make_pose_limits(data);
  EXPECT_EQ(joint_limit_loss(limits, testing::bent_limbs(model, 1.7f)).item<float>(), 0.0f);
  torch::Tensor pose = model.zero_pose(1);
  const int neck = model_joint_of_smpl(data, 12);
  pose[0][neck][1] = 3.0f;  // head turned 172 degrees
  const torch::Tensor loss = joint_limit_loss(limits, pose);
  EXPECT_NEAR(loss.item<float>(), std::pow(3.0f - 60.0f * M_PI / 180.0f, 2.0f), 1e-3);
}

TEST(PoseLimits, TorsoTwistAddsUpOverTheSpineAndIgnoresTheBodysFrame) {
  const BodyModelData data = default_body();
  const BodyModel model(data);
  const torch::Tensor betas = model.zero_betas(1);
  EXPECT_LT(torso_twist(model.smpl_joints(model.forward(betas, model.zero_pose(1)))).abs().item<float>(), 0.02f);
  // Each spine joint turned by 0.5 rad about the vertical: within its own limit, 1.5 rad in all.
  torch::Tensor pose = model.zero_pose(1);
  for (int smpl : {3, 6, 9}) pose[0][model_joint_of_smpl(data, smpl)][1] = 0.5f;
  const PoseLimits limits = make_pose_limits(data);
  EXPECT_EQ(joint_limit_loss(limits, pose).item<float>(), 0.0f);
  const torch::Tensor joints = model.smpl_joints(model.forward(betas, pose));
  const float twist = torso_twist(joints).item<float>();
  EXPECT_NEAR(std::abs(twist), 1.5f, 0.05f);
  // The same in any frame: the body turned and moved.
  const torch::Tensor turn = torch::tensor({{0.36f, 0.48f, -0.8f}, {-0.8f, 0.6f, 0.0f}, {0.48f, 0.64f, 0.6f}});
  EXPECT_NEAR(torso_twist(torch::matmul(joints, turn.t()) + 2.0f).item<float>(), twist, 1e-4);
  EXPECT_NEAR(torso_twist_loss(joints, 1.0).item<float>(), std::pow(std::abs(twist) - 1.0f, 2.0f), 1e-5);
  EXPECT_EQ(torso_twist_loss(joints, 1.6).item<float>(), 0.0f);
  // Turned the other way, the other sign; the gradient turns the chest back.
  torch::Tensor back = (-pose).clone().requires_grad_(true);
  const torch::Tensor other = torso_twist(model.smpl_joints(model.forward(betas, back)));
  EXPECT_NEAR(other.item<float>(), -twist, 0.05f);
  torso_twist_loss(model.smpl_joints(model.forward(betas, back)), 1.0).sum().backward();
  const int spine3 = model_joint_of_smpl(data, 9);
  EXPECT_GT(back.grad()[0][spine3][1].item<float>() * back[0][spine3][1].item<float>(), 0.0f);  // descent reduces |twist|
}

TEST(PoseLimits, BlazePoseTwistFollowsTheJointsTwist) {
  const BodyModelData data = default_body();
  const BodyModel model(data);
  const torch::Tensor betas = model.zero_betas(1);
  for (float turn : {0.0f, 0.4f, -0.8f}) {
    torch::Tensor pose = model.zero_pose(1);
    for (int smpl : {3, 6, 9}) pose[0][model_joint_of_smpl(data, smpl)][1] = turn / 3;
    const BodyOutput out = model.forward(betas, pose);
    const float joints_twist = torso_twist(model.smpl_joints(out)).item<float>();
    const float landmarks_twist = blazepose_torso_twist(model.blazepose_landmarks(out)).item<float>();
    EXPECT_NEAR(joints_twist, turn, 0.06f);
    // The landmarks lie on the skin, the joints inside: a few degrees apart at most.
    EXPECT_NEAR(landmarks_twist, joints_twist, 5.0f * M_PI / 180.0f) << "turn " << turn;
  }
}

}  // namespace
}  // namespace atu::body
