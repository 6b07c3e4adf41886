// Test helper: a loss's autograd gradient against central finite differences. Header-only,
// included by the fit layer's tests.
#pragma once

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <functional>

namespace atu::fit::testing {

// Central differences (step 1e-6) of a scalar loss f at every element of p (float64,
// requires grad), each within 1e-6 + 1e-4 |numeric| of the analytic gradient.
inline void expect_gradient_matches_finite_differences(const std::function<torch::Tensor(const torch::Tensor&)>& f,
                                                       const torch::Tensor& p) {
  f(p).backward();
  const torch::Tensor analytic = p.grad().clone();
  torch::NoGradGuard no_grad;
  for (int64_t i = 0; i < p.numel(); ++i) {
    torch::Tensor plus = p.detach().clone(), minus = p.detach().clone();
    plus.view(-1)[i] += 1e-6;
    minus.view(-1)[i] -= 1e-6;
    const double numeric = (f(plus) - f(minus)).item<double>() / 2e-6;
    EXPECT_NEAR(analytic.view(-1)[i].item<double>(), numeric, 1e-6 + 1e-4 * std::abs(numeric)) << i;
  }
}

}  // namespace atu::fit::testing
