#include "atu/fit/landmark_fit.h"

#include <gtest/gtest.h>

#include "atu/core/error.h"

namespace atu::fit {
namespace {

TEST(LandmarkFit, EachFrameGetsTheMedianDistanceOfItsConfidentLandmarks) {
  const int64_t T = 4, K = 33;
  const double height = 640;
  torch::Tensor observed = torch::zeros({T, K, 3});
  observed.select(2, 2).fill_(0.9f);
  torch::Tensor projected = torch::zeros({T, K, 2});
  // Frame 0 exact; frame 1 every point 6.4 px off (0.01 image heights) but three points 640 px
  // off (a misplaced hand: the median ignores it); frame 2 every point 64 px off; frame 3 seen
  // in 5 landmarks only.
  projected[1].select(1, 0).fill_(6.4f);
  for (int k : {15, 16, 17}) projected[1][k][1] = 640.0f;
  projected[2].select(1, 1).fill_(-64.0f);
  observed[3].select(1, 2).fill_(0.0f);
  for (int k = 0; k < 5; ++k) observed[3][k][2] = 1.0f;
  torch::Tensor valid = torch::ones({K});
  const LandmarkFit fit = measure_landmark_fit(projected, observed, valid, height, 0.05);
  ASSERT_EQ(fit.error.size(0), T);
  EXPECT_NEAR(fit.error[0].item<double>(), 0.0, 1e-6);
  EXPECT_NEAR(fit.error[1].item<double>(), 0.01, 1e-6);
  EXPECT_NEAR(fit.error[2].item<double>(), 0.1, 1e-6);
  EXPECT_EQ(fit.error[3].item<float>(), -1.0f);
  EXPECT_EQ(fit.measured, 3);
  EXPECT_EQ(fit.poor, std::vector<int>{2});
  EXPECT_NEAR(fit.median, 0.01, 1e-6);
  EXPECT_NEAR(fit.worst, 0.1, 1e-6);
  EXPECT_NEAR(fit.p90, 0.1, 1e-6);

  // Landmarks the body model lacks do not count, nor do those below the confidence.
  valid.slice(0, 6, K).fill_(0.0f);
  observed[0][0][2] = 0.3f;
  const LandmarkFit few = measure_landmark_fit(projected, observed, valid, height, 0.05);
  EXPECT_EQ(few.error[0].item<float>(), -1.0f);  // 5 confident landmarks left
  EXPECT_NEAR(few.error[2].item<double>(), 0.1, 1e-6);
}

TEST(LandmarkFit, NoFramesAndBadShapes) {
  const LandmarkFit none = measure_landmark_fit(torch::zeros({0, 33, 2}), torch::zeros({0, 33, 3}), torch::ones({33}), 640, 0.05);
  EXPECT_EQ(none.measured, 0);
  EXPECT_EQ(none.worst, 0.0);
  EXPECT_TRUE(none.poor.empty());
  EXPECT_THROW(measure_landmark_fit(torch::zeros({2, 33, 3}), torch::zeros({2, 33, 3}), torch::ones({33}), 640, 0.05), Error);
  EXPECT_THROW(measure_landmark_fit(torch::zeros({2, 33, 2}), torch::zeros({3, 33, 3}), torch::ones({33}), 640, 0.05), Error);
}

TEST(LandmarkFit, FrameRunsAreWrittenAsRanges) {
  EXPECT_EQ(frame_runs({}), "");
  EXPECT_EQ(frame_runs({7}), "7");
  EXPECT_EQ(frame_runs({3, 4, 5, 9, 12, 13}), "3-5, 9, 12-13");
  EXPECT_EQ(frame_runs({1, 3, 5, 7}, 2), "1, 3, ...");
}

}  // namespace
}  // namespace atu::fit
