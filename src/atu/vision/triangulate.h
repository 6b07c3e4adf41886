// Multi-view triangulation of landmarks: confidence-weighted DLT over the views that see a
// point. Outlier views (a swapped left/right, a wrong detection) are rejected by consensus:
// every pair of views proposes a point, the one most confident views agree with (reprojection
// error under a fraction of the image height) wins, and the point is re-solved from them.
#pragma once

#include <vector>

#include "atu/core/matrix_types.h"
#include "atu/render/camera.h"

namespace atu::vision {

struct Observation {
  int view = 0;
  Eigen::Vector2d pixel;
  double confidence = 0;  // views below min_confidence are not used
};

struct TriangulatedPoint {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  double confidence = 0;   // mean confidence of the inlier views, times the inlier fraction
  int inliers = 0;
  double mean_error_px = 0;  // reprojection error over the inliers
  bool valid = false;        // at least two inlier views
};

struct TriangulationOptions {
  double min_confidence = 0.5;
  double max_error_fraction = 0.03;  // reprojection outlier threshold, fraction of image height
};

TriangulatedPoint triangulate(const std::vector<render::Camera>& cameras, const std::vector<Observation>& observations,
                              const TriangulationOptions& options = {});

}  // namespace atu::vision
