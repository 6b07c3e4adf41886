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
  std::vector<size_t> candidates;
  for (size_t i = 0; i < obs.size(); ++i) {
    if (obs[i].confidence >= options.min_confidence) candidates.push_back(i);
  }
  if (candidates.size() < 2) return out;
  const auto error_fraction = [&](size_t i, const Eigen::Vector3d& x) {
    const render::Camera& c = cameras[obs[i].view];
    return reprojection_error(c, x, obs[i].pixel) / c.height;
  };
  // The views that agree with x, and their summed confidence.
  const auto consensus = [&](const Eigen::Vector3d& x, std::vector<char>& use) {
    use.assign(obs.size(), 0);
    double score = 0;
    for (size_t i : candidates) {
      if (x.allFinite() && error_fraction(i, x) <= options.max_error_fraction) {
        use[i] = 1;
        score += obs[i].confidence;
      }
    }
    return score;
  };
  // Hypotheses from every pair of views (16 views: 120 small solves), so that a label swapped
  // in many views cannot pull the least-squares point off every view; keep the pair with the
  // most confident consensus, then re-solve from its inliers until the set settles.
  std::vector<char> best_use, use, pair(obs.size(), 0);
  double best_score = -1;
  for (size_t a = 0; a < candidates.size(); ++a) {
    for (size_t b = a + 1; b < candidates.size(); ++b) {
      std::fill(pair.begin(), pair.end(), 0);
      pair[candidates[a]] = pair[candidates[b]] = 1;
      const double score = consensus(solve_dlt(cameras, obs, pair), use);
      if (score > best_score) {
        best_score = score;
        best_use = use;
      }
    }
  }
  int kept = 0;
  for (char u : best_use) kept += u;
  Eigen::Vector3d x;
  if (kept < 2) {
    // No two views agree: fall back to dropping the worst view of the joint solution.
    best_use.assign(obs.size(), 0);
    for (size_t i : candidates) best_use[i] = 1;
    x = solve_dlt(cameras, obs, best_use);
    for (;;) {
      int worst = -1;
      double worst_error = 0;
      kept = 0;
      for (size_t i : candidates) {
        if (!best_use[i]) continue;
        ++kept;
        const double e = error_fraction(i, x);
        if (e > worst_error) {
          worst_error = e;
          worst = static_cast<int>(i);
        }
      }
      if (worst < 0 || worst_error <= options.max_error_fraction || kept <= 2) break;
      best_use[worst] = 0;
      x = solve_dlt(cameras, obs, best_use);
    }
  } else {
    for (int round = 0; round < 4; ++round) {
      x = solve_dlt(cameras, obs, best_use);
      consensus(x, use);
      int n = 0;
      for (char u : use) n += u;
      if (n < 2 || use == best_use) break;
      best_use = use;
    }
  }
  double confidence = 0, error = 0;
  for (size_t i = 0; i < obs.size(); ++i) {
    if (!best_use[i]) continue;
    ++out.inliers;
    confidence += obs[i].confidence;
    error += reprojection_error(cameras[obs[i].view], x, obs[i].pixel);
  }
  out.position = x;
  out.valid = out.inliers >= 2 && x.allFinite();
  out.mean_error_px = out.inliers ? error / out.inliers : 0.0;
  out.confidence = out.valid ? confidence / static_cast<double>(candidates.size()) : 0.0;
  return out;
}

}  // namespace atu::vision
