#include "atu/fit/foot_contacts.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "atu/core/error.h"

namespace atu::fit {
namespace {

// T frames of landmarks (pixels, confidence 1): the left heel and toe (29, 31) still, the right
// ones (30, 32) moving `right_px` pixels per frame along x.
torch::Tensor feet_landmarks(int64_t T, double right_px) {
  torch::Tensor lm = torch::zeros({T, 33, 3}, torch::kFloat32);
  lm.select(2, 2).fill_(1.0f);
  for (int64_t t = 0; t < T; ++t) {
    lm[t][29][0] = 100.0f, lm[t][29][1] = 600.0f;
    lm[t][31][0] = 120.0f, lm[t][31][1] = 610.0f;
    lm[t][30][0] = static_cast<float>(200 + right_px * t), lm[t][30][1] = 600.0f;
    lm[t][32][0] = static_cast<float>(220 + right_px * t), lm[t][32][1] = 610.0f;
  }
  return lm;
}

TEST(FootContacts, AStillFootIsPlantedAndAMovingOneIsNot) {
  const torch::Tensor w = foot_contact_weights(feet_landmarks(6, 10.0), 640, 30, {});
  ASSERT_EQ(w.sizes(), (torch::IntArrayRef{5, 4}));
  for (int64_t t = 0; t < 5; ++t) {
    EXPECT_FLOAT_EQ(w[t][0].item<float>(), 1.0f);  // left heel
    EXPECT_FLOAT_EQ(w[t][2].item<float>(), 1.0f);  // left toe
    EXPECT_LT(w[t][1].item<float>(), 1e-3f);       // right heel, 10 px per frame
    EXPECT_LT(w[t][3].item<float>(), 1e-3f);
  }
  // At the still speed (0.004 image heights per 1/30 s: 2.56 px per frame at 640 px) the weight is 1/e.
  const torch::Tensor slow = foot_contact_weights(feet_landmarks(3, 2.56), 640, 30, {});
  EXPECT_NEAR(slow[0][1].item<float>(), std::exp(-1.0), 1e-4);
  // The same pixels per frame at 60 fps are twice the speed: exp(-4).
  const torch::Tensor fast = foot_contact_weights(feet_landmarks(3, 2.56), 640, 60, {});
  EXPECT_NEAR(fast[0][1].item<float>(), std::exp(-4.0), 1e-5);
}

TEST(FootContacts, UnseenFramesAndNonFiniteLandmarksGiveNoWeight) {
  torch::Tensor lm = feet_landmarks(5, 0.0);
  lm[2].select(1, 2).fill_(0.0f);  // no person in frame 2
  lm[4][29][0] = std::numeric_limits<float>::quiet_NaN();
  const torch::Tensor w = foot_contact_weights(lm, 640, 30, {});
  EXPECT_FLOAT_EQ(w[0][0].item<float>(), 1.0f);
  EXPECT_EQ(w[1].abs().sum().item<float>(), 0.0f);  // frames 1 -> 2
  EXPECT_EQ(w[2].abs().sum().item<float>(), 0.0f);  // frames 2 -> 3
  EXPECT_EQ(w[3][0].item<float>(), 0.0f);           // the NaN heel
  EXPECT_FLOAT_EQ(w[3][2].item<float>(), 1.0f);
  EXPECT_TRUE(torch::isfinite(w).all().item<bool>());
  EXPECT_EQ(foot_contact_weights(lm.slice(0, 0, 1), 640, 30, {}).size(0), 0);
}

TEST(FootContacts, AStillFootHeldUpIsNotPlanted) {
  const int64_t T = 4;
  const torch::Tensor lm = feet_landmarks(T, 0.0);  // every foot point still in the image
  torch::Tensor world = torch::zeros({T, 33, 3}, torch::kFloat32);
  world.index_put_({torch::indexing::Slice(), 30, 1}, 0.9f);  // the right foot on the floor (+y down)
  world.index_put_({torch::indexing::Slice(), 32, 1}, 0.9f);
  world.index_put_({torch::indexing::Slice(), 29, 1}, 0.7f);  // the left foot 0.2 m above it
  world.index_put_({torch::indexing::Slice(), 31, 1}, 0.86f);  // its toe 4 cm above it
  const torch::Tensor w = foot_contact_weights(lm, 640, 30, world);
  EXPECT_FLOAT_EQ(w[0][1].item<float>(), 1.0f);
  EXPECT_NEAR(w[0][0].item<float>(), std::exp(-std::pow(0.2 / 0.08, 2)), 1e-5);
  EXPECT_NEAR(w[0][2].item<float>(), std::exp(-std::pow(0.04 / 0.08, 2)), 1e-5);
}

TEST(FootContacts, BadShapesAreRefused) {
  EXPECT_THROW(foot_contact_weights(torch::zeros({4, 17, 3}), 640, 30, {}), Error);
  EXPECT_THROW(foot_contact_weights(feet_landmarks(4, 0.0), 0, 30, {}), Error);
  EXPECT_THROW(foot_contact_weights(feet_landmarks(4, 0.0), 640, 30, torch::zeros({3, 33, 3})), Error);
}

}  // namespace
}  // namespace atu::fit
