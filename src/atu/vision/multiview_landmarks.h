// 3D landmarks of a mesh: render it from cameras around it (the conditioning look: grey on
// white), run BlazePose in every view and triangulate each landmark. This is how the paper
// gets the 3D joints J it registers the body model to.
#pragma once

#include <array>
#include <vector>

#include "atu/core/matrix_types.h"
#include "atu/render/camera.h"
#include "atu/vision/blazepose.h"
#include "atu/vision/landmark_joints.h"
#include "atu/vision/triangulate.h"

namespace atu::vision {

struct MultiViewOptions {
  int views = 16;
  int width = 512;
  int height = 768;
  float vertical_fov_deg = 35;
  float max_azimuth_deg = 135;  // views spread over [-max, max] around the front (the back view confuses left and right)
  int supersample = 2;
};

struct MultiViewLandmarks {
  std::vector<render::Camera> cameras;
  std::vector<PoseResult> views;         // BlazePose in each view
  int views_with_person = 0;
  int views_swapped = 0;                 // views whose left and right labels were swapped to agree
  std::array<TriangulatedPoint, 33> landmarks;  // in the mesh's frame
  MappedJoints joints;                    // the 24 SMPL joints from them (metres if the mesh is)
};

// vertices (V,3) float32, any frame with +Y up and the front towards +Z (atu's normalised
// frame); faces (F,3).
MultiViewLandmarks triangulate_mesh_landmarks(const MatX3f& vertices, const MatX3i& faces, BlazePose& pose,
                                              const MultiViewOptions& options = {});

// The cameras triangulate_mesh_landmarks uses, for reuse and tests.
std::vector<render::Camera> multiview_cameras(const MatX3f& vertices, const MultiViewOptions& options);

}  // namespace atu::vision
