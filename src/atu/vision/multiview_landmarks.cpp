#include "atu/vision/multiview_landmarks.h"

#include "atu/core/log.h"
#include "atu/geometry/triangle_mesh.h"
#include "atu/render/shade.h"
#include "atu/vision/left_right_swaps.h"

namespace atu::vision {
namespace {

void triangulate_all(MultiViewLandmarks& out) {
  for (int l = 0; l < 33; ++l) {
    std::vector<Observation> obs;
    for (size_t v = 0; v < out.views.size(); ++v) {
      if (!out.views[v].found) continue;
      const Landmark& lm = out.views[v].landmarks[l];
      obs.push_back({static_cast<int>(v), {lm.x, lm.y}, lm.visibility});
    }
    out.landmarks[l] = triangulate(out.cameras, obs);
  }
}

// Reprojection error (pixels, confidence weighted) of a view's paired landmarks against the
// triangulated points, with the labels as detected or swapped left for right.
double paired_error(const MultiViewLandmarks& m, size_t view, bool swapped) {
  const render::Camera& camera = m.cameras[view];
  double sum = 0;
  for (const auto& pair : kLeftRightLandmarks) {
    for (int side = 0; side < 2; ++side) {
      const TriangulatedPoint& p = m.landmarks[pair[side]];
      const Landmark& lm = m.views[view].landmarks[pair[swapped ? 1 - side : side]];
      if (!p.valid) continue;
      const Eigen::Vector3f in_camera = camera.to_camera(p.position.cast<float>());
      if (in_camera.z() <= 1e-6f) continue;
      sum += lm.visibility * (camera.project(in_camera).cast<double>() - Eigen::Vector2d(lm.x, lm.y)).norm();
    }
  }
  return sum;
}

}  // namespace

std::vector<render::Camera> multiview_cameras(const MatX3f& vertices, const MultiViewOptions& o) {
  const Eigen::AlignedBox3f box = geometry::bounding_box(vertices);
  std::vector<render::Camera> cameras;
  for (int i = 0; i < o.views; ++i) {
    const float t = o.views > 1 ? static_cast<float>(i) / (o.views - 1) : 0.5f;
    const float azimuth = -o.max_azimuth_deg + 2 * o.max_azimuth_deg * t;
    const float elevation = i % 2 == 0 ? 0.0f : 15.0f;
    const float distance = render::framing_distance(box, azimuth, elevation, o.vertical_fov_deg, o.width, o.height);
    cameras.push_back(render::orbit_camera(azimuth, elevation, distance, o.vertical_fov_deg, o.width, o.height, box.center()));
  }
  return cameras;
}

MultiViewLandmarks triangulate_mesh_landmarks(const MatX3f& vertices, const MatX3i& faces, BlazePose& pose,
                                              const MultiViewOptions& options) {
  MultiViewLandmarks out;
  out.cameras = multiview_cameras(vertices, options);
  render::ShadeOptions shade;
  shade.supersample = options.supersample;
  for (const render::Camera& camera : out.cameras) {
    const Image view = render::render_shaded(vertices, faces, camera, shade);
    out.views.push_back(pose.detect(view));
    out.views_with_person += out.views.back().found;
  }
  // BlazePose confuses left and right in views from the side and behind: triangulate, swap
  // the labels of every view that agrees much better with the points swapped, triangulate again.
  triangulate_all(out);
  int swapped = 0;
  for (size_t v = 0; v < out.views.size(); ++v) {
    if (!out.views[v].found) continue;
    if (paired_error(out, v, true) < 0.5 * paired_error(out, v, false)) {
      swap_left_right_labels(out.views[v].landmarks);
      ++swapped;
    }
  }
  if (swapped > 0) triangulate_all(out);
  std::array<Eigen::Vector3d, 33> points;
  std::array<double, 33> confidence;
  for (int l = 0; l < 33; ++l) {
    points[l] = out.landmarks[l].position;
    confidence[l] = out.landmarks[l].confidence;
  }
  out.joints = smpl_joints_from_points(points, confidence);
  spdlog::debug("multi-view landmarks: person in {} of {} views; left and right swapped in {}", out.views_with_person,
                out.views.size(), swapped);
  out.views_swapped = swapped;
  return out;
}

}  // namespace atu::vision
