#include "atu/fit/temporal_filter.h"

#include <gtest/gtest.h>

namespace atu::fit {
namespace {

TEST(TemporalFilter, OddReflectionKeepsLinesAndTheStartAndDampsJitter) {
  const torch::Tensor t = torch::arange(20, torch::kFloat64).view({20, 1, 1});
  const torch::Tensor line = 0.3 * t * torch::tensor({1.0, -2.0}, torch::kFloat64).view({1, 1, 2});  // (20,1,2)
  const torch::Tensor smoothed = gaussian_smooth_in_time(line, 1.5, SequenceEdges::kOddReflect);
  ASSERT_EQ(smoothed.sizes(), line.sizes());
  EXPECT_LT((smoothed - line).abs().max().item<double>(), 1e-12);

  // Alternating jitter on a line: damped to a small fraction away from the ends (the odd
  // reflection turns it over there), and frame 0's zero kept.
  const torch::Tensor sign = 1 - 2 * (t.remainder(2));
  torch::Tensor jitter = line + 0.1 * sign;
  jitter[0].zero_();
  const torch::Tensor filtered = gaussian_smooth_in_time(jitter, 1.5, SequenceEdges::kOddReflect);
  EXPECT_LT(filtered[0].abs().max().item<double>(), 1e-12);
  EXPECT_LT((filtered - line).slice(0, 5, 15).abs().max().item<double>(), 0.01);
}

TEST(TemporalFilter, ClampRepeatsTheEndsAndSmallInputsPassThrough) {
  const torch::Tensor x = torch::tensor({0.0, 0.0, 0.0, 3.0, 3.0, 3.0}, torch::kFloat32);
  const torch::Tensor s = gaussian_smooth_in_time(x, 1.0, SequenceEdges::kClamp);
  EXPECT_NEAR(s[0].item<double>(), 0.0, 0.02);  // the clamped start sees zeros but for the kernel's tail
  EXPECT_NEAR(s[5].item<double>(), 3.0, 0.02);
  EXPECT_NEAR((s[2] + s[3]).item<double>(), 3.0, 1e-5);  // symmetric step
  EXPECT_LT(s[2].item<double>(), 1.0);
  EXPECT_GT(s[2].item<double>(), 0.5);
  // The kernel's radius is cut to the sequence: two frames still average.
  const torch::Tensor two = gaussian_smooth_in_time(torch::tensor({0.0, 1.0}), 5.0, SequenceEdges::kClamp);
  EXPECT_GT(two[0].item<double>(), 0.3);
  EXPECT_TRUE(gaussian_smooth_in_time(x, 0.0, SequenceEdges::kClamp).equal(x));
  EXPECT_TRUE(gaussian_smooth_in_time(x.slice(0, 0, 1), 2.0, SequenceEdges::kOddReflect).equal(x.slice(0, 0, 1)));
}

}  // namespace
}  // namespace atu::fit
