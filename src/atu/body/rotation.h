// Differentiable rotation conversions on batched tensors (any leading shape "..."), in the
// conventions of SMPL (axis-angle, local to the parent) and of VPoser-style priors (6D:
// the first two columns of the matrix, Zhou et al. 2019).
#pragma once

#include <torch/torch.h>

namespace atu::body {

// axis_angle (...,3) -> rotation matrices (...,3,3). Smooth at zero (gradient = skew map).
torch::Tensor axis_angle_to_matrix(const torch::Tensor& axis_angle);

// rotation matrices (...,3,3) -> axis-angle (...,3), angle in [0, pi]. Not differentiable at pi.
torch::Tensor matrix_to_axis_angle(const torch::Tensor& matrix);

// 6D (...,6) -> rotation matrices (...,3,3) by Gram-Schmidt of the two columns.
torch::Tensor rotation_6d_to_matrix(const torch::Tensor& d6);

// rotation matrices (...,3,3) -> 6D (...,6): the first two columns, column-major.
torch::Tensor matrix_to_rotation_6d(const torch::Tensor& matrix);

// Angle in radians of each rotation (...,3,3) -> (...), stable near 0 and pi.
torch::Tensor rotation_angle(const torch::Tensor& matrix);

}  // namespace atu::body
