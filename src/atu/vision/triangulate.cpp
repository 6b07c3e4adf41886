#include "atu/vision/triangulate.h"

#include <Eigen/SVD>
#include <algorithm>

namespace atu::vision {
namespace {

Eigen::Vector3d solve_dlt(const std::vector<render::Camera>& cameras, const std::vector<Observation>& obs,
                          const std::vector<char>& use) {
  int rows = 0;
  for (char u : use) rows += u ? 2 : 0;
  Eigen::MatrixXd a(rows, 4);
  int r = 0;
  for (size_t i = 0; i < obs.size(); ++i) {
    if (!use[i]) continue;
    const Eigen::Matrix<double, 3, 4> p = cameras[obs[i].view].projection_matrix();
    // Rows scaled by confidence and normalised so every view weighs the same per pixel.
    const double w = obs[i].confidence;
    Eigen::RowVector4d row_x = obs[i].pixel.x() * p.row(2) - p.row(0);
    Eigen::RowVector4d row_y = obs[i].pixel.y() * p.row(2) - p.row(1);
    a.row(r++) = w * row_x / std::max(1e-12, row_x.head<3>().norm());
    a.row(r++) = w * row_y / std::max(1e-12, row_y.head<3>().norm());
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeFullV);
  const Eigen::Vector4d x = svd.matrixV().col(3);
  return x.head<3>() / x(3);
}

double reprojection_error(const render::Camera& c, const Eigen::Vector3d& x, const Eigen::Vector2d& pixel) {
  const Eigen::Vector3f in_cam = c.to_camera(x.cast<float>());
  if (in_cam.z() <= 1e-6f) return 1e9;
  return (c.project(in_cam).cast<double>() - pixel).norm();
}

}  // namespace

TriangulatedPoint triangulate(const std::vector<render::Camera>& cameras, const std::vector<Observation>& obs,
                              const TriangulationOptions& options) {
  TriangulatedPoint out;
  std::vector<char> use(obs.size(), 0);
  int candidates = 0;
  for (size_t i = 0; i < obs.size(); ++i) {
    use[i] = obs[i].confidence >= options.min_confidence;
    candidates += use[i];
  }
  if (candidates < 2) return out;
  // Drop the worst view while it is an outlier and at least two remain.
  Eigen::Vector3d x = solve_dlt(cameras, obs, use);
  for (;;) {
    int worst = -1;
    double worst_error = 0;
    for (size_t i = 0; i < obs.size(); ++i) {
      if (!use[i]) continue;
      const render::Camera& c = cameras[obs[i].view];
      const double e = reprojection_error(c, x, obs[i].pixel) / c.height;
      if (e > worst_error) {
        worst_error = e;
        worst = static_cast<int>(i);
      }
    }
    int kept = 0;
    for (char u : use) kept += u;
    if (worst < 0 || worst_error <= options.max_error_fraction || kept <= 2) break;
    use[worst] = 0;
    x = solve_dlt(cameras, obs, use);
  }
  double confidence = 0, error = 0;
  for (size_t i = 0; i < obs.size(); ++i) {
    if (!use[i]) continue;
    ++out.inliers;
    confidence += obs[i].confidence;
    error += reprojection_error(cameras[obs[i].view], x, obs[i].pixel);
  }
  out.position = x;
  out.valid = out.inliers >= 2 && x.allFinite();
  out.mean_error_px = error / out.inliers;
  out.confidence = out.valid ? confidence / out.inliers * out.inliers / static_cast<double>(candidates) : 0.0;
  return out;
}

}  // namespace atu::vision
