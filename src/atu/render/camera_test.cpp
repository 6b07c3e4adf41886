#include "atu/render/camera.h"

#include <gtest/gtest.h>

namespace atu::render {
namespace {

TEST(Camera, FrontOrbitSeesTheMeshsLeftOnTheImageRight) {
  const Camera c = orbit_camera(0, 0, 3, 40, 640, 480);
  EXPECT_NEAR((c.centre_in_world() - Eigen::Vector3f(0, 0, 3)).norm(), 0, 1e-5);
  // +X (the left side of a mesh facing +Z) appears right of centre; +Y appears above.
  const Eigen::Vector2f right = c.project(c.to_camera({0.5f, 0, 0}));
  const Eigen::Vector2f up = c.project(c.to_camera({0, 0.5f, 0}));
  EXPECT_GT(right.x(), c.cx);
  EXPECT_LT(up.y(), c.cy);
  EXPECT_NEAR(c.project(c.to_camera({0, 0, 0})).x(), 320.0f, 1e-4);
}

TEST(Camera, SideOrbitLooksFromPlusX) {
  const Camera c = orbit_camera(90, 0, 2, 40, 100, 100);
  EXPECT_NEAR((c.centre_in_world() - Eigen::Vector3f(2, 0, 0)).norm(), 0, 1e-5);
  EXPECT_GT(c.to_camera({0, 0, 0}).z(), 1.99f);
}

TEST(Camera, ProjectionMatrixMatchesProject) {
  const Camera c = orbit_camera(30, 20, 2.5f, 35, 384, 640, {0.1f, 0.2f, 0});
  const Eigen::Vector3f x(0.2f, -0.3f, 0.1f);
  const Eigen::Vector3d h = c.projection_matrix() * x.cast<double>().homogeneous();
  const Eigen::Vector2f p = c.project(c.to_camera(x));
  EXPECT_NEAR(h.x() / h.z(), p.x(), 1e-3);
  EXPECT_NEAR(h.y() / h.z(), p.y(), 1e-3);
}

TEST(Camera, ScaledAndResizedKeepTheView) {
  const Camera c = orbit_camera(10, 5, 2, 40, 768, 1280);
  const Camera half = c.resized(384, 640);
  const Eigen::Vector3f x(0.1f, 0.3f, -0.1f);
  EXPECT_NEAR(half.project(half.to_camera(x)).x() * 2, c.project(c.to_camera(x)).x(), 1e-3);
  EXPECT_EQ(c.scaled(3).width, 2304);
}

TEST(Camera, FramingDistanceFitsTheBox) {
  const Eigen::AlignedBox3f box(Eigen::Vector3f(-0.3f, -0.5f, -0.1f), Eigen::Vector3f(0.3f, 0.5f, 0.1f));
  for (auto [w, h] : {std::pair{768, 1280}, std::pair{1280, 768}}) {
    const float d = framing_distance(box, 0, 0, 40, w, h);
    const Camera c = orbit_camera(0, 0, d, 40, w, h);
    float max_y = 0;
    for (int i = 0; i < 8; ++i) {
      const Eigen::Vector2f p = c.project(c.to_camera(box.corner(static_cast<Eigen::AlignedBox3f::CornerType>(i))));
      EXPECT_GE(p.x(), 0);
      EXPECT_LE(p.x(), w);
      max_y = std::max(max_y, std::abs(p.y() - c.cy));
    }
    EXPECT_GT(max_y, 0.4f * h);  // tight: the tall box fills most of the height
  }
}

}  // namespace
}  // namespace atu::render
