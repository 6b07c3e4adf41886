#include "atu/fit/landmark_calibration.h"

#include <gtest/gtest.h>

#include "atu/core/error.h"

namespace atu::fit {
namespace {

// Two frames of a left arm (shoulder 11, elbow 13, wrist 15): hanging at frame 0, raised with
// the forearm pointing up at frame 1 and foreshortened to half its length; the nose (0) still.
struct Arm {
  torch::Tensor observed = torch::zeros({2, 33, 3});
  torch::Tensor model_px = torch::zeros({33, 2});
  torch::Tensor use = torch::zeros({33});
};

Arm raised_arm() {
  Arm a;
  const auto set = [&](int t, int k, float x, float y) {
    a.observed[t][k][0] = x;
    a.observed[t][k][1] = y;
    a.observed[t][k][2] = 1;
  };
  set(0, 0, 50, 10), set(0, 11, 60, 40), set(0, 13, 60, 70), set(0, 15, 60, 100);  // +y down: the forearm points down
  set(1, 0, 50, 10), set(1, 11, 60, 40), set(1, 13, 90, 40), set(1, 15, 90, 25);   // the forearm up, 15 px long
  // The model's frame-0 points: BlazePose's wrist lies 4 px up the forearm and 2 px to the
  // image's right of them (x +2); its nose 3 px to the left.
  a.model_px[15][0] = 58, a.model_px[15][1] = 104;
  a.model_px[13][0] = 60, a.model_px[13][1] = 70;
  a.model_px[11][0] = 60, a.model_px[11][1] = 40;
  a.model_px[0][0] = 53, a.model_px[0][1] = 10;
  for (int k : {0, 11, 13, 15}) a.use[k] = 1;
  return a;
}

TEST(LandmarkCalibration, AFixedBiasWithoutFollowingTheLimbs) {
  const Arm a = raised_arm();
  const torch::Tensor out = calibrated_landmarks(a.observed, a.model_px, a.use, false);
  // Every frame loses frame 0's difference: the wrist (+2, -4) px, the nose (-3, 0).
  EXPECT_NEAR(out[1][15][0].item<double>(), 88, 1e-5);
  EXPECT_NEAR(out[1][15][1].item<double>(), 29, 1e-5);
  EXPECT_NEAR(out[1][0][0].item<double>(), 53, 1e-5);
  EXPECT_TRUE(torch::equal(out.select(2, 2), a.observed.select(2, 2)));
  // Frame 0 becomes the model's points.
  EXPECT_LT((out[0].slice(1, 0, 2).index_select(0, torch::tensor({0, 11, 13, 15})) -
             a.model_px.index_select(0, torch::tensor({0, 11, 13, 15})))
                .abs()
                .max()
                .item<double>(),
            1e-5);
}

TEST(LandmarkCalibration, TheWristsBiasTurnsAndForeshortensWithTheForearm) {
  const Arm a = raised_arm();
  const torch::Tensor out = calibrated_landmarks(a.observed, a.model_px, a.use, true);
  // Frame 0: the forearm u = (0, 1), its normal n = (-u_y, u_x) = (-1, 0); the bias (2, -4) is
  // -4 along u and -2 along n. Frame 1: u = (0, -1) at half the length, n = (1, 0); the bias is
  // -2 along u and -2 along n, i.e. (-2, 2) px.
  EXPECT_NEAR(out[1][15][0].item<double>(), 90 - (-2), 1e-4);
  EXPECT_NEAR(out[1][15][1].item<double>(), 25 - 2, 1e-4);
  // Frame 0 as without following; the nose keeps its fixed bias.
  EXPECT_NEAR(out[0][15][0].item<double>(), 58, 1e-4);
  EXPECT_NEAR(out[0][15][1].item<double>(), 104, 1e-4);
  EXPECT_NEAR(out[1][0][0].item<double>(), 53, 1e-5);
}

TEST(LandmarkCalibration, AnUnseenElbowFallsBackToTheFixedBias) {
  Arm a = raised_arm();
  a.observed[1][13][2] = 0;
  const torch::Tensor out = calibrated_landmarks(a.observed, a.model_px, a.use, true);
  EXPECT_NEAR(out[1][15][0].item<double>(), 88, 1e-5);
  EXPECT_NEAR(out[1][15][1].item<double>(), 29, 1e-5);
  EXPECT_FALSE(torch::isnan(out).any().item<bool>());
  EXPECT_THROW(calibrated_landmarks(a.observed.slice(1, 0, 20), a.model_px, a.use, true), Error);
}

}  // namespace
}  // namespace atu::fit
