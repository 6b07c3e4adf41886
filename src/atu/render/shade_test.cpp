#include "atu/render/shade.h"

#include <gtest/gtest.h>

#include "atu/geometry/primitives.h"

namespace atu::render {
namespace {

TEST(Shade, GreySphereOnWhite) {
  const geometry::TriangleMesh sphere = geometry::make_uv_sphere({0, 0, 0}, 0.5f, 32, 48);
  const Camera cam = orbit_camera(0, 0, 2.5f, 40, 96, 128);
  const Image image = render_shaded(sphere.vertices, sphere.faces, cam);
  ASSERT_EQ(image.width, 96);
  ASSERT_EQ(image.height, 128);
  EXPECT_EQ(image.at(0, 0)[0], 255);
  EXPECT_EQ(image.at(95, 127)[1], 255);
  const uint8_t* centre = image.at(48, 64);
  EXPECT_EQ(centre[0], centre[1]);
  EXPECT_GT(centre[0], 120);
  EXPECT_LT(centre[0], 230);
  // The lit side (upper left) is brighter than the lower right.
  EXPECT_GT(image.at(38, 50)[0], image.at(58, 80)[0]);
  // Antialiasing: some edge pixels are between the background and the surface.
  int partial = 0;
  for (int x = 0; x < 96; ++x) {
    const uint8_t v = image.at(x, 64)[0];
    if (v > 0 && v < 250 && (x < 30 || x > 66)) ++partial;
  }
  EXPECT_GE(partial, 2);
}

// The same mesh and camera give the same pixels every time, however the threads are scheduled.
TEST(Shade, RepeatedRendersAreIdentical) {
  const geometry::TriangleMesh sphere = geometry::make_uv_sphere({0, 0, 0}, 0.5f, 64, 96);
  const Camera cam = orbit_camera(0, 0, 2.5f, 40, 192, 320);
  const Image first = render_shaded(sphere.vertices, sphere.faces, cam);
  for (int repeat = 0; repeat < 30; ++repeat) {
    const Image again = render_shaded(sphere.vertices, sphere.faces, cam);
    ASSERT_EQ(again.pixels, first.pixels) << "repeat " << repeat;
  }
}

TEST(Shade, InsideOutMeshShadesLikeTheOriginal) {
  const geometry::TriangleMesh sphere = geometry::make_uv_sphere({0, 0, 0}, 0.5f, 16, 24);
  MatX3i flipped = sphere.faces;
  flipped.col(1).swap(flipped.col(2));
  const Camera cam = orbit_camera(0, 0, 2.5f, 40, 48, 48);
  ShadeOptions faceted;
  faceted.smooth_normals = false;
  EXPECT_EQ(render_shaded(sphere.vertices, sphere.faces, cam, faceted).pixels,
            render_shaded(sphere.vertices, flipped, cam, faceted).pixels);
}

TEST(Shade, MaskCoversTheMesh) {
  const geometry::TriangleMesh box = geometry::make_box({0, 0, 0}, {0.5f, 0.5f, 0.5f});
  const Camera cam = orbit_camera(0, 0, 3, 40, 64, 64);
  const Image mask = render_mask(box.vertices, box.faces, cam);
  EXPECT_EQ(mask.at(32, 32)[0], 255);
  EXPECT_EQ(mask.at(1, 1)[0], 0);
}

}  // namespace
}  // namespace atu::render
