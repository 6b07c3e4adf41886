// Joint regressors (J,V) fitted so that joints follow the surface across a model's shape
// space: each joint is an affine combination of nearby vertices whose weights reproduce
// the joint's position on every sample shape (least squares, pulled towards equal weights).
// MakeHuman defines joints as centres of helper cubes and the default body analytically;
// both become SMPL-style regressors this way.
#pragma once

#include <vector>

#include "atu/core/matrix_types.h"

namespace atu::body {

// samples: N shapes (V,3) of one topology; joints: N x (J,3) the joint positions on each;
// candidates: per joint, the vertices it may use. Returns (J,V), each row summing to 1.
MatXf fit_joint_regressor(const std::vector<MatX3f>& samples, const std::vector<MatX3f>& joints,
                          const std::vector<std::vector<int>>& candidates, float regularisation = 1e-6f);

// The k vertices of `vertices` nearest to point.
std::vector<int> nearest_vertices(const MatX3f& vertices, const Eigen::Vector3f& point, int k);

}  // namespace atu::body
