#include "atu/render/rasterize.h"

#include <gtest/gtest.h>

#include <limits>

#include "atu/core/parallel.h"
#include "atu/geometry/primitives.h"

namespace atu::render {
namespace {

// Slow reference: for every pixel, intersect its ray with every face (Moller-Trumbore) and
// keep the nearest hit at z >= near.
RasterBuffers reference_rasterize(const MatX3f& v, const MatX3i& f, const Camera& c, float near = 1e-3f) {
  RasterBuffers out;
  out.width = c.width;
  out.height = c.height;
  out.depth.assign(static_cast<size_t>(c.width) * c.height, std::numeric_limits<float>::infinity());
  out.face_id.assign(out.depth.size(), -1);
  out.bary.assign(out.depth.size() * 3, 0);
  std::vector<Eigen::Vector3d> cam(v.rows());
  for (Eigen::Index i = 0; i < v.rows(); ++i) cam[i] = c.to_camera(v.row(i).transpose()).cast<double>();
  for (int y = 0; y < c.height; ++y) {
    for (int x = 0; x < c.width; ++x) {
      const Eigen::Vector3d dir((x + 0.5 - c.cx) / c.fx, (y + 0.5 - c.cy) / c.fy, 1.0);
      for (Eigen::Index fi = 0; fi < f.rows(); ++fi) {
        const Eigen::Vector3d a = cam[f(fi, 0)], b = cam[f(fi, 1)], cc = cam[f(fi, 2)];
        const Eigen::Vector3d e1 = b - a, e2 = cc - a, p = dir.cross(e2);
        const double det = e1.dot(p);
        if (std::abs(det) < 1e-14) continue;
        const Eigen::Vector3d t = -a;
        const double u = t.dot(p) / det;
        const Eigen::Vector3d q = t.cross(e1);
        const double w = dir.dot(q) / det;
        const double s = e2.dot(q) / det;  // ray parameter = camera z since dir.z = 1
        if (u < 0 || w < 0 || u + w > 1 || s < near) continue;
        const size_t idx = static_cast<size_t>(y) * c.width + x;
        if (s < out.depth[idx]) {
          out.depth[idx] = static_cast<float>(s);
          out.face_id[idx] = static_cast<int>(fi);
          out.bary[idx * 3] = static_cast<float>(1 - u - w);
          out.bary[idx * 3 + 1] = static_cast<float>(u);
          out.bary[idx * 3 + 2] = static_cast<float>(w);
        }
      }
    }
  }
  return out;
}

// Fraction of pixels whose face differs; depth and barycentric errors where faces agree.
struct Comparison {
  double face_mismatch = 0;
  float max_depth_error = 0;
  float max_bary_error = 0;
};

Comparison compare(const RasterBuffers& a, const RasterBuffers& b) {
  Comparison c;
  int64_t mismatch = 0;
  for (size_t i = 0; i < a.face_id.size(); ++i) {
    if (a.face_id[i] != b.face_id[i]) {
      ++mismatch;
      continue;
    }
    if (a.face_id[i] < 0) continue;
    c.max_depth_error = std::max(c.max_depth_error, std::abs(a.depth[i] - b.depth[i]));
    for (int k = 0; k < 3; ++k) c.max_bary_error = std::max(c.max_bary_error, std::abs(a.bary[i * 3 + k] - b.bary[i * 3 + k]));
  }
  c.face_mismatch = static_cast<double>(mismatch) / a.face_id.size();
  return c;
}

TEST(Rasterize, MatchesRayCastingReferenceOnASphere) {
  const geometry::TriangleMesh sphere = geometry::make_uv_sphere({0.1f, 0.05f, 0}, 0.5f, 12, 18);
  for (auto [w, h] : {std::pair{61, 47}, std::pair{40, 72}}) {
    const Camera cam = orbit_camera(25, 15, 2.0f, 45, w, h);
    const Comparison c = compare(rasterize(sphere.vertices, sphere.faces, cam), reference_rasterize(sphere.vertices, sphere.faces, cam));
    EXPECT_LT(c.face_mismatch, 0.01) << w << "x" << h;  // only ties along shared edges differ
    EXPECT_LT(c.max_depth_error, 1e-4);
    EXPECT_LT(c.max_bary_error, 1e-3);
  }
}

TEST(Rasterize, BarycentricsArePerspectiveCorrect) {
  // A quad receding in depth: interpolated 3D points must lie on each pixel's ray.
  MatX3f v(4, 3);
  v << -1, -1, 1, 1, -1, 1, 1, 1, 6, -1, 1, 6;
  MatX3i f(2, 3);
  f << 0, 1, 2, 0, 2, 3;
  const Camera cam = look_at({0, 0, -1}, {0, 0, 1}, {0, -1, 0}, 60, 64, 64);
  const RasterBuffers r = rasterize(v, f, cam);
  ASSERT_GT(r.covered_count(), 500);
  double max_error = 0;
  for (int y = 0; y < 64; ++y) {
    for (int x = 0; x < 64; ++x) {
      const size_t i = static_cast<size_t>(y) * 64 + x;
      const int face = r.face_id[i];
      if (face < 0) continue;
      Eigen::Vector3f p = Eigen::Vector3f::Zero();
      for (int k = 0; k < 3; ++k) p += r.bary[i * 3 + k] * v.row(f(face, k)).transpose();
      const Eigen::Vector2f px = cam.project(cam.to_camera(p));
      max_error = std::max<double>(max_error, (px - Eigen::Vector2f(x + 0.5f, y + 0.5f)).norm());
      EXPECT_NEAR(cam.to_camera(p).z(), r.depth[i], 1e-3);
    }
  }
  EXPECT_LT(max_error, 1e-2);
}

TEST(Rasterize, NearerFaceWins) {
  MatX3f v(6, 3);
  v << -1, -1, 3, 1, -1, 3, 0, 1, 3,  // far, face 0
      -1, -1, 2, 1, -1, 2, 0, 1, 2;   // near, face 1
  MatX3i f(2, 3);
  f << 0, 1, 2, 3, 4, 5;
  const Camera cam = look_at({0, 0, 0}, {0, 0, 1}, {0, -1, 0}, 90, 32, 32);
  const RasterBuffers r = rasterize(v, f, cam);
  EXPECT_EQ(r.face_id[16 * 32 + 16], 1);
  EXPECT_NEAR(r.depth[16 * 32 + 16], 2.0f, 1e-5);
}

TEST(Rasterize, FacesCrossingTheNearPlaneAreClipped) {
  // A floor-like quad from behind the camera to far in front.
  MatX3f v(4, 3);
  v << -2, 0.5f, -3, 2, 0.5f, -3, 2, 0.5f, 10, -2, 0.5f, 10;
  MatX3i f(2, 3);
  f << 0, 1, 2, 0, 2, 3;
  const Camera cam = look_at({0, 0, 0}, {0, 0, 1}, {0, -1, 0}, 90, 48, 40);
  const RasterBuffers r = rasterize(v, f, cam);
  const RasterBuffers ref = reference_rasterize(v, f, cam);
  const Comparison c = compare(r, ref);
  EXPECT_GT(r.covered_count(), 100);
  EXPECT_LT(c.face_mismatch, 0.03);
  EXPECT_LT(c.max_depth_error, 1e-2);
  for (size_t i = 0; i < r.face_id.size(); ++i) {
    if (r.face_id[i] < 0) continue;
    EXPECT_GE(r.depth[i], 1e-3f);
    EXPECT_NEAR(r.bary[i * 3] + r.bary[i * 3 + 1] + r.bary[i * 3 + 2], 1.0f, 1e-4);
  }
}

TEST(Rasterize, BehindOffscreenAndDegenerateFacesDrawNothing) {
  MatX3f v(9, 3);
  v << -1, -1, -2, 1, -1, -2, 0, 1, -2,  // behind the camera
      50, 50, 3, 51, 50, 3, 50, 51, 3,     // off-screen
      0, 0, 3, 0.5f, 0.5f, 3, 1, 1, 3;     // collinear
  MatX3i f(4, 3);
  f << 0, 1, 2, 3, 4, 5, 6, 7, 8, 6, 6, 7;
  const Camera cam = look_at({0, 0, 0}, {0, 0, 1}, {0, -1, 0}, 60, 31, 17);
  EXPECT_EQ(rasterize(v, f, cam).covered_count(), 0);
  EXPECT_EQ(rasterize(MatX3f(0, 3), MatX3i(0, 3), cam).covered_count(), 0);
}

TEST(Rasterize, SameResultOnOneAndTwoThreads) {
  const geometry::TriangleMesh sphere = geometry::make_uv_sphere({0, 0, 0}, 0.6f, 40, 60);
  const Camera cam = orbit_camera(0, 0, 2, 40, 333, 517);
  set_num_threads(1);
  const RasterBuffers one = rasterize(sphere.vertices, sphere.faces, cam);
  set_num_threads(2);
  const RasterBuffers two = rasterize(sphere.vertices, sphere.faces, cam);
  EXPECT_EQ(one.face_id, two.face_id);
  EXPECT_EQ(one.depth, two.depth);
}

TEST(Rasterize, BackfaceCullingKeepsFrontFaces) {
  const geometry::TriangleMesh sphere = geometry::make_uv_sphere({0, 0, 0}, 0.5f, 16, 24);
  const Camera cam = orbit_camera(0, 0, 2, 40, 64, 64);
  RasterOptions cull;
  cull.cull_backfaces = true;
  EXPECT_EQ(rasterize(sphere.vertices, sphere.faces, cam, cull).face_id, rasterize(sphere.vertices, sphere.faces, cam).face_id);
  MatX3i inside_out = sphere.faces;
  inside_out.col(1).swap(inside_out.col(2));
  // Turned inside out, the culled render sees the inside of the far hemisphere.
  const RasterBuffers far = rasterize(sphere.vertices, inside_out, cam, cull);
  EXPECT_NEAR(far.depth[32 * 64 + 32], 2.5f, 0.02f);
  EXPECT_NEAR(rasterize(sphere.vertices, sphere.faces, cam, cull).depth[32 * 64 + 32], 1.5f, 0.02f);
}

}  // namespace
}  // namespace atu::render
