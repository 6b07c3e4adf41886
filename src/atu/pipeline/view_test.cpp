#include "atu/pipeline/view.h"

#include <gtest/gtest.h>

#include "atu/core/atomic_file.h"
#include "atu/core/error.h"
#include "atu/core/testing.h"

namespace atu::pipeline {
namespace {

TEST(View, RoundTripsThroughJson) {
  const auto dir = testing::fresh_temp_dir("view");
  View view;
  view.camera = render::orbit_camera(20, 10, 2.2f, 35, 384, 640);
  geometry::Normalization n;
  n.scale = 0.57f;
  n.rotation = geometry::rotation_to_y_up(geometry::UpAxis::kPosZ);
  n.offset = {0.1f, -0.2f, 0.3f};
  n.up = geometry::UpAxis::kPosZ;
  view.normalization = n;
  write_view(dir / "cam.json", view);
  const View back = read_view(dir / "cam.json");
  EXPECT_EQ(back.camera.width, 384);
  EXPECT_FLOAT_EQ(back.camera.fx, view.camera.fx);
  EXPECT_TRUE(back.camera.cam_from_world_rotation.isApprox(view.camera.cam_from_world_rotation, 1e-6f));
  EXPECT_TRUE(back.camera.cam_from_world_translation.isApprox(view.camera.cam_from_world_translation, 1e-6f));
  ASSERT_TRUE(back.normalization.has_value());
  EXPECT_FLOAT_EQ(back.normalization->scale, 0.57f);
  EXPECT_EQ(back.normalization->up, geometry::UpAxis::kPosZ);
}

TEST(View, BadFilesNameTheProblem) {
  const auto dir = testing::fresh_temp_dir("view_bad");
  write_file_atomic(dir / "a.json", "{not json", "test");
  EXPECT_THROW(read_view(dir / "a.json"), Error);
  write_file_atomic(dir / "b.json", R"({"width": 10, "height": 10, "fx": 1, "fy": 1, "cx": 5})", "test");
  try {
    read_view(dir / "b.json");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'cy'"), std::string::npos) << e.what();
  }
}

TEST(View, DefaultCameraFramesTheMesh) {
  MatX3f v(2, 3);
  v << -0.2f, -0.5f, -0.1f, 0.2f, 0.5f, 0.1f;
  const render::Camera c = make_camera(v, {});
  EXPECT_EQ(c.width, 768);
  EXPECT_EQ(c.height, 1280);
  const Eigen::Vector2f top = c.project(c.to_camera({0, 0.5f, 0}));
  EXPECT_GT(top.y(), 0);
  EXPECT_LT(top.y(), 0.15f * 1280);
  CameraSettings bad;
  bad.width = 0;
  EXPECT_THROW(make_camera(v, bad), Error);
}

}  // namespace
}  // namespace atu::pipeline
