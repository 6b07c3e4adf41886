// The conditioning render of the paper: a light grey Lambert-shaded mesh on a pure white
// background, antialiased by supersampling. The same look is used for the reference videos,
// multi-view landmark renders and previews, so BlazePose and the VDM always see one style.
#pragma once

#include "atu/core/image.h"
#include "atu/core/matrix_types.h"
#include "atu/render/camera.h"
#include "atu/render/rasterize.h"

namespace atu::render {

struct ShadeOptions {
  float albedo = 0.8f;             // light grey
  float ambient = 0.25f;           // fraction of the albedo lit without the light
  // Direction towards the light in the camera frame: a headlight from the upper left, so
  // relief reads without hard shadows.
  Eigen::Vector3f light_in_cam = Eigen::Vector3f(-0.35f, -0.45f, -1.0f).normalized();
  int supersample = 3;             // samples per pixel along each axis (1 = no antialiasing)
  bool smooth_normals = true;      // interpolate vertex normals (false: faceted)
  uint8_t background = 255;        // white
};

// Shaded RGB image at the camera's size. vertices (V,3) world; faces (F,3).
Image render_shaded(const MatX3f& vertices, const MatX3i& faces, const Camera& camera,
                    const ShadeOptions& options = {});

// Foreground mask (1 byte per pixel, 0/255) of the mesh at the camera's size.
Image render_mask(const MatX3f& vertices, const MatX3i& faces, const Camera& camera);

}  // namespace atu::render
