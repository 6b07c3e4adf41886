#include "atu/render/shade.h"

#include <algorithm>
#include <cmath>

#include "atu/geometry/triangle_mesh.h"

namespace atu::render {
namespace {

// What shading needs per vertex and face, in the camera frame, computed once per render.
struct ShadingInputs {
  MatX3f normals_in_cam;         // (V,3) vertex (or unused) normals
  std::vector<float> side;       // (F) +1 when the front of the face is seen, -1 when its back
  MatX3f face_normals_in_cam;    // (F,3) for faceted shading
};

ShadingInputs shading_inputs(const MatX3f& vertices, const MatX3i& faces, const Camera& camera, bool smooth) {
  ShadingInputs in;
  const Eigen::Matrix3f& r = camera.cam_from_world_rotation;
  if (smooth) in.normals_in_cam = geometry::vertex_normals(vertices, faces) * r.transpose();
  in.side.resize(static_cast<size_t>(faces.rows()));
  in.face_normals_in_cam.resize(faces.rows(), 3);
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    const Eigen::Vector3f p0 = vertices.row(faces(f, 0)), p1 = vertices.row(faces(f, 1)), p2 = vertices.row(faces(f, 2));
    const Eigen::Vector3f n = r * (p1 - p0).cross(p2 - p0);
    // The camera-frame position of a corner is the viewing ray to it: the front is seen when
    // the normal points against it. Two-sided, so inside-out meshes shade the same.
    in.side[f] = n.dot(r * p0 + camera.cam_from_world_translation) > 0 ? -1.0f : 1.0f;
    const float len = n.norm();
    in.face_normals_in_cam.row(f) = len > 0 ? Eigen::RowVector3f(n.transpose() / len) : Eigen::RowVector3f::Zero();
  }
  return in;
}

}  // namespace

Image render_shaded(const MatX3f& vertices, const MatX3i& faces, const Camera& camera, const ShadeOptions& options) {
  const int s = std::max(1, options.supersample);
  const Camera fine = camera.scaled(static_cast<float>(s));
  const ShadingInputs in = shading_inputs(vertices, faces, fine, options.smooth_normals);
  const Eigen::Vector3f light = options.light_in_cam.normalized();
  const float background = options.background / 255.0f;
  const float inv = 1.0f / static_cast<float>(s * s);

  Image image(camera.width, camera.height, 3);
  // Bands of whole output rows: each band is shaded and averaged down as soon as it is done.
  const int band_rows = s * std::max(1, 16 / s);
  rasterize_bands(vertices, faces, fine, {}, band_rows, [&](const RasterBand& band) {
    std::vector<float> intensity(static_cast<size_t>(band.row_end - band.row_begin) * band.width);
    for (size_t i = 0; i < intensity.size(); ++i) {
      const int f = band.face_id[i];
      if (f < 0) {
        intensity[i] = background;
        continue;
      }
      Eigen::Vector3f n;
      if (options.smooth_normals) {
        const float* w = band.bary + 3 * i;
        n = (w[0] * in.normals_in_cam.row(faces(f, 0)) + w[1] * in.normals_in_cam.row(faces(f, 1)) +
             w[2] * in.normals_in_cam.row(faces(f, 2)))
                .transpose();
      } else {
        n = in.face_normals_in_cam.row(f).transpose();
      }
      const float len = n.norm();
      const float lambert = len > 0 ? std::max(0.0f, in.side[f] * n.dot(light) / len) : 0.0f;
      intensity[i] = options.albedo * (options.ambient + (1.0f - options.ambient) * lambert);
    }
    const int out_begin = band.row_begin / s;
    const int out_end = std::min(camera.height, (band.row_end + s - 1) / s);
    for (int y = out_begin; y < out_end; ++y) {
      for (int x = 0; x < camera.width; ++x) {
        float sum = 0;
        for (int sy = 0; sy < s; ++sy) {
          const int fy = std::min(band.row_end - 1, y * s + sy) - band.row_begin;
          for (int sx = 0; sx < s; ++sx) {
            const int fx = std::min(band.width - 1, x * s + sx);
            sum += intensity[static_cast<size_t>(fy) * band.width + fx];
          }
        }
        const uint8_t value = static_cast<uint8_t>(std::clamp(std::lround(sum * inv * 255.0f), 0L, 255L));
        uint8_t* p = image.at(x, y);
        p[0] = p[1] = p[2] = value;
      }
    }
  });
  return image;
}

Image render_mask(const MatX3f& vertices, const MatX3i& faces, const Camera& camera) {
  Image mask(camera.width, camera.height, 1);
  rasterize_bands(vertices, faces, camera, {}, 16, [&](const RasterBand& band) {
    const size_t first = static_cast<size_t>(band.row_begin) * band.width;
    const size_t count = static_cast<size_t>(band.row_end - band.row_begin) * band.width;
    for (size_t i = 0; i < count; ++i) mask.pixels[first + i] = band.face_id[i] >= 0 ? 255 : 0;
  });
  return mask;
}

}  // namespace atu::render
