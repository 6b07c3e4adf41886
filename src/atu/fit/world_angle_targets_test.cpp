#include "atu/fit/world_angle_targets.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace atu::fit {
namespace {

// Landmarks (T,33,3) whose shoulders are turned about the vertical spine by twist[t] radians
// against the hips; the other points stay at the origin.
torch::Tensor turned_torsos(const std::vector<double>& twist) {
  const int64_t T = static_cast<int64_t>(twist.size());
  torch::Tensor p = torch::zeros({T, 33, 3}, torch::kFloat32);
  for (int64_t t = 0; t < T; ++t) {
    const double c = std::cos(twist[t]) * 0.2, s = std::sin(twist[t]) * 0.2;
    p[t][23] = torch::tensor({0.1f, 0.0f, 0.0f});
    p[t][24] = torch::tensor({-0.1f, 0.0f, 0.0f});
    // Left minus right along +x at zero twist; a turn by a about +y (the spine) takes x to (cos a, -sin a).
    p[t][11] = torch::tensor({static_cast<float>(c), 0.5f, static_cast<float>(-s)});
    p[t][12] = torch::tensor({static_cast<float>(-c), 0.5f, static_cast<float>(s)});
  }
  return p;
}

TEST(WorldAngleTargets, TheMedianDropsSingleFrameJumpsAndKeepsATurn) {
  std::vector<double> twist(30);
  for (int t = 0; t < 30; ++t) twist[t] = t < 15 ? 0.0 : 0.6;  // a turn at frame 15 that lasts
  twist[5] = 2.0;                                              // a one-frame jump of 115 degrees
  const torch::Tensor observed = turned_torsos(twist);
  const WorldAngleTargets single = make_world_twist_targets(observed, torch::ones({30, 33}), 1);
  ASSERT_EQ(single.angle.size(0), 30);
  // The sign convention is body::torso_twist's; what matters here is its size and the median.
  const double sign = single.angle[20].item<double>() > 0 ? 1.0 : -1.0;
  EXPECT_NEAR(sign * single.angle[20].item<double>(), 0.6, 1e-5);
  EXPECT_NEAR(sign * single.angle[5].item<double>(), 2.0, 1e-5);
  const WorldAngleTargets median = make_world_twist_targets(observed, torch::ones({30, 33}), 9);
  EXPECT_NEAR(median.angle[5].item<double>(), 0.0, 1e-5);
  EXPECT_NEAR(sign * median.angle[12].item<double>(), 0.0, 1e-5);
  EXPECT_NEAR(sign * median.angle[18].item<double>(), 0.6, 1e-5);
  EXPECT_NEAR(sign * median.angle[29].item<double>(), 0.6, 1e-5);
  EXPECT_TRUE(torch::allclose(median.confidence, torch::ones({30})));
}

TEST(WorldAngleTargets, ATurnPastHalfARevolutionStaysContinuous) {
  std::vector<double> twist(20);
  for (int t = 0; t < 20; ++t) twist[t] = 2.6 + 0.1 * t;  // through pi at t = 5.4
  const WorldAngleTargets out = make_world_twist_targets(turned_torsos(twist), torch::ones({20, 33}), 5);
  const torch::Tensor steps = (out.angle.slice(0, 1) - out.angle.slice(0, 0, -1)).abs();
  EXPECT_LT(steps.max().item<double>(), 0.11) << out.angle;
  // Inside the ends the median of a steady turn is the turn itself: frames 2 and 17, 1.5 rad apart.
  EXPECT_NEAR(std::abs(out.angle[17].item<double>() - out.angle[2].item<double>()), 1.5, 1e-4);
}

TEST(WorldAngleTargets, UnseenTorsosGiveNoTargetAndNoNaN) {
  std::vector<double> twist(12, 0.3);
  torch::Tensor observed = turned_torsos(twist);
  torch::Tensor confidence = torch::ones({12, 33});
  confidence.slice(0, 0, 7).select(1, 23).zero_();  // frames 0-6: a hip unseen
  observed.slice(0, 0, 3).fill_(std::nanf(""));      // frames 0-2: no landmarks at all
  const WorldAngleTargets out = make_world_twist_targets(observed, confidence, 5);
  EXPECT_FALSE(torch::isnan(out.angle).any().item<bool>());
  EXPECT_EQ(out.confidence.slice(0, 0, 5).abs().sum().item<double>(), 0.0);  // no seen frame within 2
  EXPECT_EQ(out.confidence[5].item<double>(), 1.0);                         // frame 7 is within its window
  EXPECT_NEAR(std::abs(out.angle[5].item<double>()), 0.3, 1e-5);
}

TEST(WorldAngleTargets, HipHeadingFollowsTheHipLineAboutTheVerticalAndNotAVerticalOne) {
  // Hips turned by 0.5 rad about the camera's vertical (y), the frames' heading then atan2(z, x).
  torch::Tensor observed = torch::zeros({6, 33, 3}, torch::kFloat32);
  for (int t = 0; t < 6; ++t) {
    observed[t][23] = torch::tensor({0.1f * std::cos(0.5f), 0.0f, 0.1f * std::sin(0.5f)});
    observed[t][24] = -observed[t][23];
  }
  observed[5][23] = torch::tensor({0.0f, 0.1f, 0.0f});  // frame 5: the hip line along the vertical
  observed[5][24] = -observed[5][23];
  const WorldAngleTargets out = make_world_hip_heading_targets(observed, torch::ones({6, 33}), 1);
  EXPECT_NEAR(out.angle[0].item<double>(), 0.5, 1e-5);
  EXPECT_NEAR(hip_heading(observed).select(0, 2).item<double>(), 0.5, 1e-5);
  EXPECT_NEAR(out.confidence[0].item<double>(), 1.0, 1e-6);
  EXPECT_NEAR(out.confidence[5].item<double>(), 0.0, 1e-6);
  // Twist targets read the shoulders too: unseen shoulders leave no twist target.
  torch::Tensor confidence = torch::ones({6, 33});
  confidence.select(1, 11).zero_();
  EXPECT_EQ(make_world_twist_targets(observed, confidence, 3).confidence.abs().sum().item<double>(), 0.0);
}

}  // namespace
}  // namespace atu::fit
