#include "atu/fit/world_landmark_targets.h"

#include <gtest/gtest.h>

namespace atu::fit {
namespace {

// A body's 33 landmarks (body units, hip-centred at the origin) and BlazePose-like
// observations of them: metres (1.7 x), frame 0's with an error that moves the arms
// and shoulders towards the camera.
struct Scene {
  torch::Tensor body0;     // (33,3)
  torch::Tensor observed;  // (T,33,3)
  torch::Tensor confidence = torch::ones({3, 33});
};

Scene make_scene() {
  Scene s;
  torch::manual_seed(3);
  s.body0 = 0.3 * torch::randn({33, 3});
  s.body0.select(0, 23).copy_(torch::tensor({0.1f, 0.0f, 0.0f}));
  s.body0.select(0, 24).copy_(torch::tensor({-0.1f, 0.0f, 0.0f}));
  torch::Tensor frame0_error = torch::zeros({33, 3});
  frame0_error.slice(0, 11, 23).select(1, 2).fill_(-0.15f);  // towards the camera
  // Frame 1: the same pose (a still video); frame 2: every landmark but the hips elsewhere.
  torch::Tensor moved = s.body0 + 0.4 * torch::randn({33, 3});
  moved.slice(0, 23, 25).copy_(s.body0.slice(0, 23, 25));
  s.observed = torch::stack({s.body0 + frame0_error, s.body0 + frame0_error, moved}) / 1.7;
  return s;
}

TEST(WorldLandmarkTargets, FrameZerosErrorHoldsWhileThePoseDoesAndNotOnceItChanged) {
  const Scene s = make_scene();
  const WorldLandmarkTargets t = make_world_landmark_targets(s.observed, s.confidence, s.body0, 0.05);
  ASSERT_TRUE(t.points.defined());
  EXPECT_NEAR(t.scale, 1.7, 0.2);  // fitted with frame 0's error in it (1.59)
  EXPECT_GT(t.frame0_difference, 0.05);
  // Frames 0 and 1 show the registered pose: their targets are the body itself.
  for (int f = 0; f < 2; ++f) {
    EXPECT_LT((t.points[f].slice(0, 11) - s.body0.slice(0, 11)).abs().max().item<double>(), 1e-5) << "frame " << f;
  }
  // Frame 2's pose is another: its targets are the scaled observation, frame 0's error not
  // carried over, also for the hips, which did not move.
  const torch::Tensor scaled2 = s.observed[2] * t.scale;
  EXPECT_LT((t.points[2] - scaled2).abs().max().item<double>(), 1e-4);
  // Face points are left out.
  EXPECT_EQ(t.confidence.slice(1, 0, 11).abs().sum().item<double>(), 0.0);
  EXPECT_EQ(t.confidence.slice(1, 11).min().item<double>(), 1.0);
}

TEST(WorldLandmarkTargets, RefusedWhenFrameZeroHasTooFewBodyPoints) {
  Scene s = make_scene();
  s.confidence.slice(1, 14).zero_();  // only 3 body points seen
  EXPECT_FALSE(make_world_landmark_targets(s.observed, s.confidence, s.body0, 0.05).points.defined());
  Scene mirrored = make_scene();
  mirrored.observed = -mirrored.observed;  // no positive scale brings it onto the body
  EXPECT_FALSE(make_world_landmark_targets(mirrored.observed, mirrored.confidence, mirrored.body0, 0.05).points.defined());
}

TEST(WorldLandmarkTargets, AnUnseenLandmarkDoesNotCarryAFrameZeroCorrection) {
  Scene s = make_scene();
  s.confidence[0][15] = 0;  // a wrist not seen at frame 0
  const WorldLandmarkTargets t = make_world_landmark_targets(s.observed, s.confidence, s.body0, 0.05);
  ASSERT_TRUE(t.points.defined());
  EXPECT_LT((t.points[1][15] - s.observed[1][15] * t.scale).abs().max().item<double>(), 1e-5);
  EXPECT_LT((t.points[1][16] - s.body0[16]).abs().max().item<double>(), 1e-5);
}

}  // namespace
}  // namespace atu::fit
