#include "atu/body/rotation.h"

#include <gtest/gtest.h>

namespace atu::body {
namespace {

TEST(Rotation, AxisAngleRoundTripIncludingZeroAndNearPi) {
  torch::manual_seed(1);
  torch::Tensor aa = torch::randn({200, 3}, torch::kFloat64);
  aa = aa / aa.norm(2, -1, true) * torch::rand({200, 1}, torch::kFloat64) * 3.1;
  aa[0].zero_();
  aa[1] = torch::tensor({0.0, 0.0, 3.14159}, torch::kFloat64);
  aa[2] = torch::tensor({3.1415, 0.0, 0.0}, torch::kFloat64);
  const torch::Tensor r = axis_angle_to_matrix(aa);
  // Orthonormal with determinant 1.
  const torch::Tensor eye = torch::eye(3, torch::kFloat64).expand({200, 3, 3});
  EXPECT_TRUE(torch::allclose(torch::matmul(r, r.transpose(1, 2)), eye, 0, 1e-12));
  EXPECT_TRUE(torch::allclose(torch::det(r), torch::ones({200}, torch::kFloat64), 0, 1e-12));
  const torch::Tensor back = axis_angle_to_matrix(matrix_to_axis_angle(r));
  EXPECT_LT((back - r).abs().max().item<double>(), 1e-6);
  EXPECT_LT((rotation_angle(r) - aa.norm(2, -1)).abs().max().item<double>(), 1e-6);
}

TEST(Rotation, GradientAtZeroIsTheSkewMap) {
  torch::Tensor aa = torch::zeros({3}, torch::TensorOptions().dtype(torch::kFloat64).requires_grad(true));
  const torch::Tensor r = axis_angle_to_matrix(aa);
  // d R(2,1) / d a_x = 1 at zero.
  const auto g = torch::autograd::grad({r[2][1]}, {aa});
  EXPECT_NEAR(g[0][0].item<double>(), 1.0, 1e-9);
  EXPECT_FALSE(torch::isnan(g[0]).any().item<bool>());
}

TEST(Rotation, SixDRoundTrip) {
  torch::manual_seed(2);
  const torch::Tensor r = axis_angle_to_matrix(torch::randn({50, 4, 3}));
  EXPECT_TRUE(torch::allclose(rotation_6d_to_matrix(matrix_to_rotation_6d(r)), r, 0, 1e-5));
  // Any 6D vector maps to a rotation.
  const torch::Tensor any = rotation_6d_to_matrix(torch::randn({20, 6}));
  EXPECT_TRUE(torch::allclose(torch::det(any), torch::ones({20}), 0, 1e-5));
}

}  // namespace
}  // namespace atu::body
