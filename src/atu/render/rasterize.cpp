#include "atu/render/rasterize.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "atu/core/parallel.h"

namespace atu::render {
namespace {

constexpr int kBandRows = 16;

// Writable storage for one band; rows are relative to row_begin.
struct BandStorage {
  int row_begin = 0;
  int width = 0;
  std::vector<float> depth;
  std::vector<int32_t> face_id;
  std::vector<float> bary;

  void reset(int begin, int rows, int w) {
    row_begin = begin;
    width = w;
    const size_t n = static_cast<size_t>(rows) * w;
    depth.assign(n, std::numeric_limits<float>::infinity());
    face_id.assign(n, -1);
    bary.assign(n * 3, 0.0f);
  }
};

// A triangle in screen space ready to rasterize: pixel coordinates, 1/z per corner and,
// for pieces of clipped faces, the barycentrics of each corner in the original face.
struct ScreenTriangle {
  float x[3], y[3], inv_z[3];
  float orig_bary[3][3];
  int face;
  bool clipped;
  int x0, x1, y0, y1;  // inclusive pixel bounds
};

struct CamVertex {
  Eigen::Vector3f p;  // camera frame
};

// Sutherland-Hodgman against z >= near for one triangle; at most 4 vertices come out.
int clip_near(const std::array<Eigen::Vector3f, 3>& in, float near, std::array<Eigen::Vector3f, 4>& out,
              std::array<Eigen::Vector3f, 4>& out_bary) {
  static const Eigen::Vector3f kCorner[3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  int n = 0;
  for (int i = 0; i < 3; ++i) {
    const int j = (i + 1) % 3;
    const Eigen::Vector3f& a = in[i];
    const Eigen::Vector3f& b = in[j];
    const bool a_in = a.z() >= near, b_in = b.z() >= near;
    if (a_in) {
      out[n] = a;
      out_bary[n] = kCorner[i];
      ++n;
    }
    if (a_in != b_in) {
      const float t = (near - a.z()) / (b.z() - a.z());
      out[n] = a + t * (b - a);
      out[n].z() = near;
      out_bary[n] = (1 - t) * kCorner[i] + t * kCorner[j];
      ++n;
    }
  }
  return n;
}

bool setup(const Camera& cam, const std::array<Eigen::Vector3f, 3>& p, const Eigen::Vector3f* bary, int face,
           bool clipped, bool cull, ScreenTriangle& t) {
  float min_x = std::numeric_limits<float>::max(), max_x = -min_x, min_y = min_x, max_y = -min_x;
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector2f s = cam.project(p[k]);
    t.x[k] = s.x();
    t.y[k] = s.y();
    t.inv_z[k] = 1.0f / p[k].z();
    min_x = std::min(min_x, s.x());
    max_x = std::max(max_x, s.x());
    min_y = std::min(min_y, s.y());
    max_y = std::max(max_y, s.y());
    if (clipped) {
      for (int c = 0; c < 3; ++c) t.orig_bary[k][c] = bary[k][c];
    }
  }
  const float area2 = (t.x[1] - t.x[0]) * (t.y[2] - t.y[0]) - (t.x[2] - t.x[0]) * (t.y[1] - t.y[0]);
  // Below 1e-4 px^2 a triangle covers no pixel centre except by rounding (collinear corners).
  if (!(std::abs(area2) > 1e-4f) || !std::isfinite(area2)) return false;
  // With y pointing down, a face counter-clockwise seen from the camera has area2 < 0.
  if (cull && area2 > 0) return false;
  // Pixel centres (i + 0.5) inside [min, max].
  t.x0 = std::max(0, static_cast<int>(std::ceil(min_x - 0.5f)));
  t.x1 = std::min(cam.width - 1, static_cast<int>(std::floor(max_x - 0.5f)));
  t.y0 = std::max(0, static_cast<int>(std::ceil(min_y - 0.5f)));
  t.y1 = std::min(cam.height - 1, static_cast<int>(std::floor(max_y - 0.5f)));
  if (t.x0 > t.x1 || t.y0 > t.y1) return false;
  t.face = face;
  t.clipped = clipped;
  return true;
}

void raster_triangle(const ScreenTriangle& t, int row_begin, int row_end, BandStorage& out) {
  const float area2 = (t.x[1] - t.x[0]) * (t.y[2] - t.y[0]) - (t.x[2] - t.x[0]) * (t.y[1] - t.y[0]);
  const float inv_area = 1.0f / area2;
  // Edge function e_k(p) = cross(v_{k+2} - v_{k+1}, p - v_{k+1}) / area2 = barycentric of v_k.
  float a[3], b[3], c[3];
  for (int k = 0; k < 3; ++k) {
    const int i = (k + 1) % 3, j = (k + 2) % 3;
    a[k] = -(t.y[j] - t.y[i]) * inv_area;  // d/dx
    b[k] = (t.x[j] - t.x[i]) * inv_area;   // d/dy
    c[k] = ((t.x[j] - t.x[i]) * (-t.y[i]) - (t.y[j] - t.y[i]) * (-t.x[i])) * inv_area;
  }
  const int y0 = std::max(t.y0, row_begin), y1 = std::min(t.y1, row_end - 1);
  const int w = out.width;
  for (int y = y0; y <= y1; ++y) {
    const float py = y + 0.5f;
    float px = t.x0 + 0.5f;
    float l0 = a[0] * px + b[0] * py + c[0];
    float l1 = a[1] * px + b[1] * py + c[1];
    float l2 = a[2] * px + b[2] * py + c[2];
    for (int x = t.x0; x <= t.x1; ++x, l0 += a[0], l1 += a[1], l2 += a[2]) {
      if (l0 < 0 || l1 < 0 || l2 < 0) continue;
      const float q0 = l0 * t.inv_z[0], q1 = l1 * t.inv_z[1], q2 = l2 * t.inv_z[2];
      const float sum = q0 + q1 + q2;
      const float z = 1.0f / sum;
      const size_t idx = static_cast<size_t>(y - out.row_begin) * w + x;
      if (!(z < out.depth[idx])) continue;
      out.depth[idx] = z;
      out.face_id[idx] = t.face;
      float b0 = q0 * z, b1 = q1 * z, b2 = q2 * z;
      if (t.clipped) {
        const float o0 = b0 * t.orig_bary[0][0] + b1 * t.orig_bary[1][0] + b2 * t.orig_bary[2][0];
        const float o1 = b0 * t.orig_bary[0][1] + b1 * t.orig_bary[1][1] + b2 * t.orig_bary[2][1];
        const float o2 = b0 * t.orig_bary[0][2] + b1 * t.orig_bary[1][2] + b2 * t.orig_bary[2][2];
        b0 = o0;
        b1 = o1;
        b2 = o2;
      }
      out.bary[idx * 3 + 0] = b0;
      out.bary[idx * 3 + 1] = b1;
      out.bary[idx * 3 + 2] = b2;
    }
  }
}

}  // namespace

int64_t RasterBuffers::covered_count() const {
  return std::count_if(face_id.begin(), face_id.end(), [](int32_t f) { return f >= 0; });
}

void rasterize_bands(const MatX3f& vertices, const MatX3i& faces, const Camera& camera, const RasterOptions& options,
                     int band_rows, const std::function<void(const RasterBand&)>& consumer) {
  band_rows = std::max(1, band_rows);
  if (camera.width <= 0 || camera.height <= 0) return;

  const Eigen::Index nv = vertices.rows();
  std::vector<Eigen::Vector3f> cam(static_cast<size_t>(nv));
  parallel_for(0, nv, 4096, [&](int64_t b, int64_t e) {
    for (int64_t i = b; i < e; ++i) cam[i] = camera.to_camera(vertices.row(i).transpose());
  });

  // Triangle setup per chunk of faces, then concatenation (clipping makes output counts vary).
  const int64_t nf = faces.rows();
  const int64_t chunk = 8192;
  const int64_t chunks = (nf + chunk - 1) / chunk;
  std::vector<std::vector<ScreenTriangle>> per_chunk(static_cast<size_t>(chunks));
  const float near = options.near;
  parallel_for(0, chunks, 1, [&](int64_t cb, int64_t ce) {
    for (int64_t ci = cb; ci < ce; ++ci) {
      auto& list = per_chunk[ci];
      list.reserve(static_cast<size_t>(chunk));
      const int64_t f_end = std::min(nf, (ci + 1) * chunk);
      for (int64_t f = ci * chunk; f < f_end; ++f) {
        const std::array<Eigen::Vector3f, 3> p = {cam[faces(f, 0)], cam[faces(f, 1)], cam[faces(f, 2)]};
        const int inside = (p[0].z() >= near) + (p[1].z() >= near) + (p[2].z() >= near);
        if (inside == 0) continue;
        ScreenTriangle t;
        if (inside == 3) {
          if (setup(camera, p, nullptr, static_cast<int>(f), false, options.cull_backfaces, t)) list.push_back(t);
          continue;
        }
        std::array<Eigen::Vector3f, 4> poly, poly_bary;
        const int n = clip_near(p, near, poly, poly_bary);
        for (int k = 1; k + 1 < n; ++k) {
          const std::array<Eigen::Vector3f, 3> q = {poly[0], poly[k], poly[k + 1]};
          const Eigen::Vector3f qb[3] = {poly_bary[0], poly_bary[k], poly_bary[k + 1]};
          if (setup(camera, q, qb, static_cast<int>(f), true, options.cull_backfaces, t)) list.push_back(t);
        }
      }
    }
  });
  std::vector<ScreenTriangle> tris;
  size_t total = 0;
  for (const auto& list : per_chunk) total += list.size();
  tris.reserve(total);
  for (auto& list : per_chunk) tris.insert(tris.end(), list.begin(), list.end());
  per_chunk.clear();

  // Bin triangle indices into bands of rows (counting sort).
  const int bands = (camera.height + band_rows - 1) / band_rows;
  std::vector<int64_t> offsets(static_cast<size_t>(bands) + 1, 0);
  for (const auto& t : tris) {
    for (int band = t.y0 / band_rows; band <= t.y1 / band_rows; ++band) offsets[band + 1]++;
  }
  for (int band = 0; band < bands; ++band) offsets[band + 1] += offsets[band];
  std::vector<int32_t> binned(static_cast<size_t>(offsets[bands]));
  std::vector<int64_t> cursor(offsets.begin(), offsets.end() - 1);
  for (size_t i = 0; i < tris.size(); ++i) {
    for (int band = tris[i].y0 / band_rows; band <= tris[i].y1 / band_rows; ++band) {
      binned[cursor[band]++] = static_cast<int32_t>(i);
    }
  }

  parallel_for(0, bands, 1, [&](int64_t bb, int64_t be) {
    BandStorage storage;
    for (int64_t band = bb; band < be; ++band) {
      const int row_begin = static_cast<int>(band) * band_rows;
      const int row_end = std::min(camera.height, row_begin + band_rows);
      storage.reset(row_begin, row_end - row_begin, camera.width);
      for (int64_t i = offsets[band]; i < offsets[band + 1]; ++i) raster_triangle(tris[binned[i]], row_begin, row_end, storage);
      consumer({row_begin, row_end, camera.width, storage.depth.data(), storage.face_id.data(), storage.bary.data()});
    }
  });
}

RasterBuffers rasterize(const MatX3f& vertices, const MatX3i& faces, const Camera& camera,
                        const RasterOptions& options) {
  RasterBuffers out;
  out.width = std::max(0, camera.width);
  out.height = std::max(0, camera.height);
  const size_t pixels = static_cast<size_t>(out.width) * out.height;
  out.depth.assign(pixels, std::numeric_limits<float>::infinity());
  out.face_id.assign(pixels, -1);
  out.bary.assign(pixels * 3, 0.0f);
  rasterize_bands(vertices, faces, camera, options, kBandRows, [&](const RasterBand& band) {
    const size_t first = static_cast<size_t>(band.row_begin) * band.width;
    const size_t count = static_cast<size_t>(band.row_end - band.row_begin) * band.width;
    std::copy(band.depth, band.depth + count, out.depth.begin() + first);
    std::copy(band.face_id, band.face_id + count, out.face_id.begin() + first);
    std::copy(band.bary, band.bary + 3 * count, out.bary.begin() + 3 * first);
  });
  return out;
}

}  // namespace atu::render
