#include "atu/body/joint_regressor.h"

#include <Eigen/Dense>
#include <algorithm>
#include <numeric>

namespace atu::body {

std::vector<int> nearest_vertices(const MatX3f& vertices, const Eigen::Vector3f& point, int k) {
  std::vector<int> order(static_cast<size_t>(vertices.rows()));
  std::iota(order.begin(), order.end(), 0);
  k = std::min<int>(k, static_cast<int>(order.size()));
  std::partial_sort(order.begin(), order.begin() + k, order.end(), [&](int a, int b) {
    return (vertices.row(a).transpose() - point).squaredNorm() < (vertices.row(b).transpose() - point).squaredNorm();
  });
  order.resize(static_cast<size_t>(k));
  return order;
}

MatXf fit_joint_regressor(const std::vector<MatX3f>& samples, const std::vector<MatX3f>& joints,
                          const std::vector<std::vector<int>>& candidates, float regularisation) {
  const Eigen::Index num_joints = static_cast<Eigen::Index>(candidates.size());
  const Eigen::Index num_vertices = samples.front().rows();
  MatXf regressor = MatXf::Zero(num_joints, num_vertices);
  for (Eigen::Index j = 0; j < num_joints; ++j) {
    const std::vector<int>& c = candidates[j];
    const Eigen::Index k = static_cast<Eigen::Index>(c.size());
    // Rows: each sample's x, y, z. Minimise |A w - b|^2 + lambda |w - 1/k|^2 with sum(w) = 1,
    // solved through the KKT system (small: k + 1 unknowns).
    Eigen::MatrixXd a(static_cast<Eigen::Index>(samples.size()) * 3, k);
    Eigen::VectorXd b(a.rows());
    for (size_t n = 0; n < samples.size(); ++n) {
      for (int axis = 0; axis < 3; ++axis) {
        const Eigen::Index row = static_cast<Eigen::Index>(n) * 3 + axis;
        for (Eigen::Index i = 0; i < k; ++i) a(row, i) = samples[n](c[i], axis);
        b(row) = joints[n](j, axis);
      }
    }
    // Scale the pull towards equal weights with how much the shapes vary (not with the
    // absolute positions, which would swamp the variation and underfit).
    double variation = 0;
    for (int axis = 0; axis < 3; ++axis) {
      Eigen::MatrixXd rows(static_cast<Eigen::Index>(samples.size()), k);
      for (size_t n = 0; n < samples.size(); ++n) rows.row(static_cast<Eigen::Index>(n)) = a.row(static_cast<Eigen::Index>(n) * 3 + axis);
      variation += (rows.rowwise() - rows.colwise().mean()).squaredNorm();
    }
    const double lambda = regularisation * std::max(variation, 1e-12) / std::max<Eigen::Index>(1, k);
    Eigen::MatrixXd kkt = Eigen::MatrixXd::Zero(k + 1, k + 1);
    kkt.topLeftCorner(k, k) = a.transpose() * a + lambda * Eigen::MatrixXd::Identity(k, k);
    kkt.block(0, k, k, 1).setOnes();
    kkt.block(k, 0, 1, k).setOnes();
    Eigen::VectorXd rhs(k + 1);
    rhs.head(k) = a.transpose() * b + lambda * Eigen::VectorXd::Constant(k, 1.0 / k);
    rhs(k) = 1.0;
    const Eigen::VectorXd solution = kkt.fullPivLu().solve(rhs);
    for (Eigen::Index i = 0; i < k; ++i) regressor(j, c[i]) = static_cast<float>(solution(i));
  }
  return regressor;
}

}  // namespace atu::body
