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
  EXPECT_LT(natural, 0.0f);        // bending the right way lowers it below the rest value
  EXPECT_NEAR(backwards, 4.0f * (std::exp(1.2f) - 1.0f), 1e-2);  // hips are not hinges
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

}  // namespace
}  // namespace atu::body
