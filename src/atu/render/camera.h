// Pinhole camera shared by every renderer (the rasterizer, shading, the differentiable
// silhouette and feature renderers) and by landmark triangulation.
//
// Frames (COLMAP's convention): world is atu's normalised frame (+Y up, the mesh faces +Z);
// camera frame x right, y down, z forward. Pixel (i, j) covers [i, i+1) x [j, j+1); its
// centre is (i + 0.5, j + 0.5).
#pragma once

#include <string>

#include "atu/core/matrix_types.h"

namespace atu::render {

struct Camera {
  int width = 0;
  int height = 0;
  float fx = 0, fy = 0;  // focal lengths, pixels
  float cx = 0, cy = 0;  // principal point, pixels
  Eigen::Matrix3f cam_from_world_rotation = Eigen::Matrix3f::Identity();
  Eigen::Vector3f cam_from_world_translation = Eigen::Vector3f::Zero();

  Eigen::Vector3f to_camera(const Eigen::Vector3f& x_world) const {
    return cam_from_world_rotation * x_world + cam_from_world_translation;
  }
  // Pixel coordinates of a camera-frame point with z > 0.
  Eigen::Vector2f project(const Eigen::Vector3f& x_cam) const {
    return {fx * x_cam.x() / x_cam.z() + cx, fy * x_cam.y() / x_cam.z() + cy};
  }
  Eigen::Vector3f centre_in_world() const {
    return -cam_from_world_rotation.transpose() * cam_from_world_translation;
  }
  // 3x4 projection matrix K [R | t] (for DLT triangulation).
  Eigen::Matrix<double, 3, 4> projection_matrix() const;

  // The same view at a different resolution (supersampling, the tracker's working size).
  Camera scaled(float factor) const;
  Camera resized(int new_width, int new_height) const;  // scales x and y independently
};

// Camera at `eye` looking at `target` with world `up` roughly up in the image; vertical
// field of view in degrees.
Camera look_at(const Eigen::Vector3f& eye, const Eigen::Vector3f& target, const Eigen::Vector3f& up,
               float vertical_fov_deg, int width, int height);

// Camera on a sphere around target: azimuth 0 looks at the mesh's front (camera on +Z),
// azimuth 90 from its left side (+X); elevation lifts the camera towards +Y.
Camera orbit_camera(float azimuth_deg, float elevation_deg, float distance, float vertical_fov_deg, int width,
                    int height, const Eigen::Vector3f& target = Eigen::Vector3f::Zero());

// Distance at which a box (world frame, centred at target) fits the image with the given
// margin (fraction of the half-size left free), for the orbit camera direction.
float framing_distance(const Eigen::AlignedBox3f& box, float azimuth_deg, float elevation_deg,
                       float vertical_fov_deg, int width, int height, float margin = 0.08f);

// How the default camera is placed around a normalised mesh.
struct CameraSettings {
  int width = 768;  // the paper's VDM resolution, portrait
  int height = 1280;
  float azimuth_deg = 0;    // 0 = front
  float elevation_deg = 0;
  float distance = 0;       // <= 0: frame the mesh's bounding box
  float vertical_fov_deg = 35;
};

// The camera for a normalised mesh (framing its bounding box unless distance > 0) with the given settings.
Camera make_camera(const MatX3f& normalized_vertices, const CameraSettings& settings);


}  // namespace atu::render
