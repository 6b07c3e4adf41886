// Hard z-buffer rasterizer, the non-differentiable core of every renderer in atu. It exposes
// per pixel the nearest face and its perspective-correct barycentrics, which the shaded
// render, the differentiable feature renderer (forward pass), silhouettes and the
// multi-view landmark back-projection all read.
//
// Written by hand (no packaged software rasterizer exposes face ids and barycentrics on a
// CPU without a GL context). Triangle-major with row-band binning: each band of rows is
// rasterized by one thread from the triangles whose bounding boxes touch it. Faces crossing
// the near plane are clipped (their pieces keep barycentrics of the original face); faces
// behind the camera or off-screen cost only their setup.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "atu/core/matrix_types.h"
#include "atu/render/camera.h"

namespace atu::render {

struct RasterOptions {
  float near = 1e-3f;           // camera-frame z of the near plane (world units)
  bool cull_backfaces = false;  // drop faces seen from behind (counter-clockwise = front)
};

struct RasterBuffers {
  int width = 0;
  int height = 0;
  std::vector<float> depth;      // (H*W) camera-frame z of the nearest surface; +inf if empty
  std::vector<int32_t> face_id;  // (H*W) index of that face, -1 if empty
  std::vector<float> bary;       // (H*W*3) its perspective-correct barycentrics (sum 1)

  bool covered(int x, int y) const { return face_id[static_cast<size_t>(y) * width + x] >= 0; }
  int64_t covered_count() const;
};

// One band of rows of the raster, valid only during the consumer call. Row r of the image is
// row (r - row_begin) of the band's arrays (width entries per row, 3 for bary).
struct RasterBand {
  int row_begin = 0;
  int row_end = 0;
  int width = 0;
  const float* depth = nullptr;
  const int32_t* face_id = nullptr;
  const float* bary = nullptr;
};

// Rasterizes band by band and hands each finished band to consumer, on the worker thread
// that made it (consumers run concurrently for different bands). Needs memory for a few
// bands only, so supersampled renders never hold the full fine-resolution buffers.
// band_rows: rows per band (>= 1; renderers that downsample use a multiple of the factor).
void rasterize_bands(const MatX3f& vertices, const MatX3i& faces, const Camera& camera, const RasterOptions& options,
                     int band_rows, const std::function<void(const RasterBand&)>& consumer);

// vertices (V,3) float32 in the world frame; faces (F,3) int32.
RasterBuffers rasterize(const MatX3f& vertices, const MatX3i& faces, const Camera& camera,
                        const RasterOptions& options = {});

}  // namespace atu::render
