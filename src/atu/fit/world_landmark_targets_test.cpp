#include "atu/fit/world_landmark_targets.h"

#include <gtest/gtest.h>

#include <cmath>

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

// Frame 0's legs lie behind the body (BlazePose's lasting bias); frame 1 the same pose, frame 2
// another pose facing the same way, frame 3 the body turned by 180 degrees about the vertical
// (the hip line reversed), frame 4 turned side-on.
TEST(WorldLandmarkTargets, TheLegsKeepFrameZerosDepthDifferenceTurnedWithTheHips) {
  Scene s = make_scene();
  const int64_t T = 5;
  const torch::Tensor leg_error = torch::zeros({33, 3});
  leg_error.slice(0, 25).select(1, 2).fill_(0.2f);  // behind: +z
  const auto turned = [](const torch::Tensor& x, double degrees) {  // about the camera's vertical (y)
    const double a = degrees * M_PI / 180;
    const torch::Tensor R = torch::tensor({std::cos(a), 0.0, -std::sin(a), 0.0, 1.0, 0.0, std::sin(a), 0.0, std::cos(a)},
                                          torch::kFloat32).view({3, 3});
    return torch::matmul(x, R.t());
  };
  torch::Tensor moved = s.body0 + 0.4 * torch::randn({33, 3});
  moved.slice(0, 23, 25).copy_(s.body0.slice(0, 23, 25));
  const torch::Tensor back = turned(moved, 180), side = turned(moved, 90);
  s.observed = torch::stack({s.body0 + leg_error, s.body0 + leg_error, moved, back, side}) / 1.7;
  s.confidence = torch::ones({T, 33});
  // The hip line's heading: atan2(z, x) of hip 24 -> 23, +90 degrees turns it by 90.
  ASSERT_NEAR(std::atan2(side[23][2].item<double>() - side[24][2].item<double>(),
                         side[23][0].item<double>() - side[24][0].item<double>()) * 180 / M_PI, 90, 1e-3);
  const WorldLandmarkTargets kept = make_world_landmark_targets(s.observed, s.confidence, s.body0, 0.05, true, 1);
  const WorldLandmarkTargets faded = make_world_landmark_targets(s.observed, s.confidence, s.body0, 0.05, false, 1);
  ASSERT_TRUE(kept.points.defined() && faded.points.defined());
  EXPECT_NEAR(kept.scale, faded.scale, 1e-9);
  const torch::Tensor legs_depth = torch::arange(25, 33);  // knees, ankles, heels, toes
  // Their depth difference at frame 0, body units (8): the error and the scale's share.
  const torch::Tensor bias = (s.observed[0] * kept.scale - s.body0).index_select(0, legs_depth).select(1, 2);
  ASSERT_GT(bias.min().item<double>(), 0.05);
  // Frames 0 and 1: the body itself either way.
  for (int f = 0; f < 2; ++f) {
    EXPECT_LT((kept.points[f].slice(0, 11) - s.body0.slice(0, 11)).abs().max().item<double>(), 1e-5) << "frame " << f;
  }
  const auto depth_shift = [&](int f) {  // (8) kept minus faded, the legs' depth
    return (kept.points[f] - faded.points[f]).index_select(0, legs_depth).select(1, 2);
  };
  EXPECT_LT((depth_shift(2) + bias).abs().max().item<double>(), 1e-4);  // removed while facing the same way
  EXPECT_LT((depth_shift(3) - bias).abs().max().item<double>(), 1e-4);  // mirrored with the back turned
  EXPECT_LT(depth_shift(4).abs().max().item<double>(), 1e-4);          // none side-on
  // Nothing else changes: the legs' image-plane parts and every other point.
  for (int f = 2; f < T; ++f) {
    torch::Tensor difference = kept.points[f] - faded.points[f];
    difference.slice(0, 25).select(1, 2).zero_();
    EXPECT_LT(difference.abs().max().item<double>(), 1e-6) << "frame " << f;
  }
}

TEST(WorldLandmarkTargets, ALegsDepthCorrectionFadesWhereTheHeadingIsUnknown) {
  Scene s = make_scene();
  s.confidence.select(1, 24).fill_(0);  // no hip line, so no heading: the legs fade as the rest
  const WorldLandmarkTargets kept = make_world_landmark_targets(s.observed, s.confidence, s.body0, 0.05, true, 1);
  const WorldLandmarkTargets faded = make_world_landmark_targets(s.observed, s.confidence, s.body0, 0.05, false, 1);
  ASSERT_TRUE(kept.points.defined());
  EXPECT_LT((kept.points - faded.points).abs().max().item<double>(), 1e-6);
}

// Frame 0's upper body lies below the body (+y, camera axes) relative to the hips, as BlazePose
// puts the default body's; frame 1 holds the pose, frame 2 is another upright pose, frame 3 that
// pose lying on its side (turned 90 degrees in the image plane), frame 4 the same with its
// shoulders unseen. spine_keep keeps that fraction of each point's frame-0 difference along the
// spine, along each frame's own spine.
TEST(WorldLandmarkTargets, TheSpinesShareOfFrameZerosDifferenceIsKeptAlongEachFramesSpine) {
  Scene s = make_scene();
  const int64_t T = 5;
  s.body0.select(0, 11).copy_(torch::tensor({0.2f, -0.5f, 0.0f}));  // shoulders above the hips (-y)
  s.body0.select(0, 12).copy_(torch::tensor({-0.2f, -0.5f, 0.0f}));
  torch::Tensor low = torch::zeros({33, 3});
  low.slice(0, 11, 23).select(1, 1).fill_(0.1f);  // shoulders and arms 0.1 low
  torch::Tensor moved = s.body0 + 0.4 * torch::randn({33, 3});
  moved.slice(0, 23, 25).copy_(s.body0.slice(0, 23, 25));
  moved.slice(0, 11, 13).copy_(s.body0.slice(0, 11, 13));  // upright: the spine along -y
  const torch::Tensor in_plane = torch::tensor({0.0f, -1.0f, 0.0f, 1.0f, 0.0f, 0.0f, 0.0f, 0.0f, 1.0f}).view({3, 3});  // about z
  const torch::Tensor lying = torch::matmul(moved, in_plane.t());
  s.observed = torch::stack({s.body0 + low, s.body0 + low, moved, lying, lying}) / 1.7;
  s.confidence = torch::ones({T, 33});
  s.confidence[4][11] = 0;
  const WorldLandmarkTargets kept = make_world_landmark_targets(s.observed, s.confidence, s.body0, 0.05, false, 1, 0.5);
  const WorldLandmarkTargets faded = make_world_landmark_targets(s.observed, s.confidence, s.body0, 0.05, false, 1, 0.0);
  ASSERT_TRUE(kept.points.defined() && faded.points.defined());
  // Frames 0 and 1 hold the pose: the body itself either way.
  for (int f = 0; f < 2; ++f) {
    EXPECT_LT((kept.points[f].slice(0, 11) - s.body0.slice(0, 11)).abs().max().item<double>(), 1e-5) << "frame " << f;
  }
  // Each point's frame-0 difference along the body's spine (-y); none for the hips, the origin.
  torch::Tensor along = -(s.observed[0] * kept.scale - s.body0).select(1, 1);  // (33)
  along.slice(0, 23, 25).zero_();
  ASSERT_LT(along.slice(0, 13, 23).max().item<double>(), -0.05);  // the arms: below, so negative along the spine
  const auto expected_shift = [&](const torch::Tensor& up) { return -0.5 * along.unsqueeze(1) * up.unsqueeze(0); };
  const torch::Tensor upright = torch::tensor({0.0f, -1.0f, 0.0f}), on_its_side = torch::tensor({1.0f, 0.0f, 0.0f});
  EXPECT_LT((kept.points[2] - faded.points[2] - expected_shift(upright)).slice(0, 11).abs().max().item<double>(), 1e-4);
  EXPECT_LT((kept.points[3] - faded.points[3] - expected_shift(on_its_side)).slice(0, 11).abs().max().item<double>(), 1e-4);
  // The shoulders unseen: frame 0's spine.
  EXPECT_LT((kept.points[4] - faded.points[4] - expected_shift(upright)).slice(0, 11).abs().max().item<double>(), 1e-4);
  // The hips are not moved.
  EXPECT_LT((kept.points - faded.points).slice(1, 23, 25).abs().max().item<double>(), 1e-6);
}

}  // namespace
}  // namespace atu::fit
