#include "atu/render/camera.h"

#include <cmath>

#include "atu/core/error.h"
#include "atu/geometry/triangle_mesh.h"

namespace atu::render {
namespace {
constexpr float kDegToRad = static_cast<float>(M_PI / 180.0);
}

Eigen::Matrix<double, 3, 4> Camera::projection_matrix() const {
  Eigen::Matrix3d k;
  k << fx, 0, cx, 0, fy, cy, 0, 0, 1;
  Eigen::Matrix<double, 3, 4> rt;
  rt.leftCols<3>() = cam_from_world_rotation.cast<double>();
  rt.col(3) = cam_from_world_translation.cast<double>();
  return k * rt;
}

Camera Camera::scaled(float factor) const {
  Camera c = *this;
  c.width = static_cast<int>(std::lround(width * factor));
  c.height = static_cast<int>(std::lround(height * factor));
  c.fx *= factor;
  c.fy *= factor;
  c.cx *= factor;
  c.cy *= factor;
  return c;
}

Camera Camera::resized(int new_width, int new_height) const {
  Camera c = *this;
  const float sx = static_cast<float>(new_width) / width, sy = static_cast<float>(new_height) / height;
  c.width = new_width;
  c.height = new_height;
  c.fx *= sx;
  c.cx *= sx;
  c.fy *= sy;
  c.cy *= sy;
  return c;
}

Camera look_at(const Eigen::Vector3f& eye, const Eigen::Vector3f& target, const Eigen::Vector3f& up,
               float vertical_fov_deg, int width, int height) {
  Camera c;
  c.width = width;
  c.height = height;
  c.fy = 0.5f * height / std::tan(0.5f * vertical_fov_deg * kDegToRad);
  c.fx = c.fy;
  c.cx = 0.5f * width;
  c.cy = 0.5f * height;
  const Eigen::Vector3f forward = (target - eye).normalized();
  Eigen::Vector3f right = forward.cross(up);
  if (right.norm() < 1e-6f) right = forward.cross(Eigen::Vector3f(0, 0, 1));  // looking straight up/down
  right.normalize();
  const Eigen::Vector3f down = forward.cross(right);
  c.cam_from_world_rotation.row(0) = right.transpose();
  c.cam_from_world_rotation.row(1) = down.transpose();
  c.cam_from_world_rotation.row(2) = forward.transpose();
  c.cam_from_world_translation = -c.cam_from_world_rotation * eye;
  return c;
}

Camera orbit_camera(float azimuth_deg, float elevation_deg, float distance, float vertical_fov_deg, int width,
                    int height, const Eigen::Vector3f& target) {
  const float az = azimuth_deg * kDegToRad, el = elevation_deg * kDegToRad;
  const Eigen::Vector3f direction(std::sin(az) * std::cos(el), std::sin(el), std::cos(az) * std::cos(el));
  return look_at(target + distance * direction, target, Eigen::Vector3f(0, 1, 0), vertical_fov_deg, width, height);
}

float framing_distance(const Eigen::AlignedBox3f& box, float azimuth_deg, float elevation_deg,
                       float vertical_fov_deg, int width, int height, float margin) {
  // Increase the distance until every corner projects inside the shrunken image; the
  // projection is monotone in distance, so bisection on [near, far] converges.
  const Eigen::Vector3f target = box.center();
  auto fits = [&](float d) {
    const Camera c = orbit_camera(azimuth_deg, elevation_deg, d, vertical_fov_deg, width, height, target);
    for (int i = 0; i < 8; ++i) {
      const Eigen::Vector3f corner = box.corner(static_cast<Eigen::AlignedBox3f::CornerType>(i));
      const Eigen::Vector3f x = c.to_camera(corner);
      if (x.z() <= 1e-4f) return false;
      const Eigen::Vector2f p = c.project(x);
      if (std::abs(p.x() - c.cx) > (1 - margin) * 0.5f * width) return false;
      if (std::abs(p.y() - c.cy) > (1 - margin) * 0.5f * height) return false;
    }
    return true;
  };
  float lo = 1e-3f, hi = 1.0f + box.diagonal().norm();
  while (!fits(hi)) hi *= 2;
  for (int i = 0; i < 40; ++i) {
    const float mid = 0.5f * (lo + hi);
    (fits(mid) ? hi : lo) = mid;
  }
  return hi;
}

Camera make_camera(const MatX3f& normalized_vertices, const CameraSettings& s) {
  if (s.width <= 0 || s.height <= 0 || s.width > 16384 || s.height > 16384) {
    fail(ErrorCode::kBadValue, "render", "", "image size {}x{} must be between 1 and 16384", s.width, s.height);
  }
  if (!(s.vertical_fov_deg > 1 && s.vertical_fov_deg < 170)) {
    fail(ErrorCode::kBadValue, "render", "", "field of view {} must be in (1, 170) degrees", s.vertical_fov_deg);
  }
  const Eigen::AlignedBox3f box = geometry::bounding_box(normalized_vertices);
  const float distance = s.distance > 0 ? s.distance
                                        : framing_distance(box, s.azimuth_deg, s.elevation_deg,
                                                                   s.vertical_fov_deg, s.width, s.height);
  return orbit_camera(s.azimuth_deg, s.elevation_deg, distance, s.vertical_fov_deg, s.width, s.height,
                              box.center());
}

}  // namespace atu::render
