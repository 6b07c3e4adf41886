#include "atu/body/rotation.h"

namespace atu::body {
namespace {

// Element (row, col) of every matrix in a (...,3,3) batch -> (...).
torch::Tensor element(const torch::Tensor& m, int64_t row, int64_t col) { return m.select(-1, col).select(-1, row); }

// (R21 - R12, R02 - R20, R10 - R01) = 2 sin(angle) * axis.
torch::Tensor skew_part(const torch::Tensor& m) {
  return torch::stack({element(m, 2, 1) - element(m, 1, 2), element(m, 0, 2) - element(m, 2, 0),
                       element(m, 1, 0) - element(m, 0, 1)},
                      -1);
}

}  // namespace

torch::Tensor axis_angle_to_matrix(const torch::Tensor& axis_angle) {
  // R = I + (sin t / t) [a]x + ((1 - cos t) / t^2) [a]x^2, with t^2 = |a|^2 + eps so that the
  // coefficients (1 and 1/2 at zero) and their gradients stay finite.
  const double eps = axis_angle.scalar_type() == torch::kFloat64 ? 1e-24 : 1e-12;
  const torch::Tensor theta2 = (axis_angle * axis_angle).sum(-1, /*keepdim=*/true) + eps;
  const torch::Tensor theta = theta2.sqrt();
  const torch::Tensor a = (theta.sin() / theta).unsqueeze(-1);
  const torch::Tensor b = ((1 - theta.cos()) / theta2).unsqueeze(-1);
  const torch::Tensor x = axis_angle.select(-1, 0), y = axis_angle.select(-1, 1), z = axis_angle.select(-1, 2);
  const torch::Tensor zero = torch::zeros_like(x);
  auto shape = axis_angle.sizes().vec();
  shape.back() = 3;
  shape.push_back(3);
  const torch::Tensor skew = torch::stack({zero, -z, y, z, zero, -x, -y, x, zero}, -1).reshape(shape);
  const torch::Tensor eye = torch::eye(3, axis_angle.options()).expand_as(skew);
  return eye + a * skew + b * torch::matmul(skew, skew);
}

torch::Tensor rotation_angle(const torch::Tensor& matrix) {
  const torch::Tensor trace = matrix.diagonal(0, -2, -1).sum(-1);
  const torch::Tensor cos = ((trace - 1) / 2).clamp(-1, 1);
  // sin from the skew part is accurate near 0 and pi where acos is not.
  const torch::Tensor s = skew_part(matrix);
  const torch::Tensor sin = s.norm(2, -1) / 2;
  return torch::atan2(sin, cos);
}

torch::Tensor matrix_to_axis_angle(const torch::Tensor& matrix) {
  const torch::Tensor angle = rotation_angle(matrix);
  const torch::Tensor axis_unnormalised = skew_part(matrix);
  // Away from pi: axis * angle = skew / (2 sin) * angle; the ratio angle / sin -> 1 at 0.
  const torch::Tensor sin = angle.sin();
  const torch::Tensor small = sin.abs() < 1e-4;
  const torch::Tensor factor = torch::where(small, 0.5 + angle * angle / 12, angle / (2 * sin.clamp_min(1e-12)));
  torch::Tensor result = axis_unnormalised * factor.unsqueeze(-1);
  // Near pi the skew part vanishes: the axis is the column of (R + I) with the largest norm.
  const torch::Tensor near_pi = (angle > 3.0) & small;
  if (near_pi.any().item<bool>()) {
    const torch::Tensor sym = (matrix + torch::eye(3, matrix.options())) / 2;  // = a a^T at pi
    const torch::Tensor best = sym.diagonal(0, -2, -1).argmax(-1);            // (...)
    auto index_shape = matrix.sizes().vec();
    index_shape.back() = 1;
    const torch::Tensor index = best.unsqueeze(-1).unsqueeze(-1).expand(index_shape);
    torch::Tensor axis = sym.gather(-1, index).squeeze(-1);  // column `best` of sym
    axis = axis / axis.norm(2, -1, true).clamp_min(1e-12);
    // Sign: agree with the (tiny) skew part when it is informative.
    const torch::Tensor sign = 1 - 2 * ((axis * axis_unnormalised).sum(-1, true) < 0).to(matrix.scalar_type());
    result = torch::where(near_pi.unsqueeze(-1), axis * sign * angle.unsqueeze(-1), result);
  }
  return result;
}

torch::Tensor rotation_6d_to_matrix(const torch::Tensor& d6) {
  const torch::Tensor a1 = d6.narrow(-1, 0, 3), a2 = d6.narrow(-1, 3, 3);
  const torch::Tensor b1 = a1 / a1.norm(2, -1, true).clamp_min(1e-8);
  torch::Tensor b2 = a2 - (b1 * a2).sum(-1, true) * b1;
  b2 = b2 / b2.norm(2, -1, true).clamp_min(1e-8);
  const torch::Tensor b3 = torch::cross(b1, b2, -1);
  return torch::stack({b1, b2, b3}, -1);  // columns
}

torch::Tensor matrix_to_rotation_6d(const torch::Tensor& matrix) {
  return torch::cat({matrix.select(-1, 0), matrix.select(-1, 1)}, -1);
}

}  // namespace atu::body
