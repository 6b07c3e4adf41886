#include "atu/vision/triangulate.h"

#include <gtest/gtest.h>

#include "atu/body/default_body.h"
#include "atu/body/point_maps.h"
#include "atu/vision/model_files.h"
#include "atu/vision/multiview_landmarks.h"

namespace atu::vision {
namespace {

std::vector<render::Camera> ring(int n) {
  std::vector<render::Camera> cams;
  for (int i = 0; i < n; ++i) cams.push_back(render::orbit_camera(-120.0f + 240.0f * i / (n - 1), 10.0f * (i % 2), 3, 35, 400, 600));
  return cams;
}

TEST(Triangulate, RecoversAPointAndRejectsAnOutlierView) {
  const auto cams = ring(8);
  const Eigen::Vector3d x(0.1, 0.3, -0.05);
  std::vector<Observation> obs;
  for (int v = 0; v < 8; ++v) {
    Eigen::Vector2d p = cams[v].project(cams[v].to_camera(x.cast<float>())).cast<double>();
    p += Eigen::Vector2d(0.3 * std::sin(v), 0.3 * std::cos(v));  // sub-pixel noise
    if (v == 3) p += Eigen::Vector2d(80, -60);                   // a wrong detection
    obs.push_back({v, p, 0.9});
  }
  obs.push_back({5, {0, 0}, 0.1});  // below the confidence threshold: ignored
  const TriangulatedPoint t = triangulate(cams, obs);
  ASSERT_TRUE(t.valid);
  EXPECT_EQ(t.inliers, 7);
  EXPECT_LT((t.position - x).norm(), 2e-3);
  EXPECT_LT(t.mean_error_px, 1.0);
}

TEST(Triangulate, TooFewViewsIsInvalid) {
  const auto cams = ring(4);
  EXPECT_FALSE(triangulate(cams, {{0, {100, 100}, 0.9}}).valid);
  EXPECT_FALSE(triangulate(cams, {{0, {100, 100}, 0.2}, {1, {120, 100}, 0.3}}).valid);
}

TEST(MultiView, DefaultBodyJointsFromSixteenViews) {
  if (!std::filesystem::exists(models_dir() / "pose_landmark_full.tflite")) GTEST_SKIP() << "BlazePose models not installed";
  const body::BodyModelData m = body::default_body();
  BlazePose pose;
  const MultiViewLandmarks r = triangulate_mesh_landmarks(m.template_vertices, m.faces, pose);
  EXPECT_GE(r.views_with_person, 15);
  const MatX3f truth = body::rest_points(m, m.smpl_joints);
  double sum = 0;
  int n = 0;
  for (int k : {1, 2, 4, 5, 7, 8, 16, 17, 18, 19, 20, 21}) {
    ASSERT_GT(r.joints.confidence[k], 0) << k;
    sum += (r.joints.position[k] - truth.row(k).transpose().cast<double>()).norm();
    ++n;
  }
  std::printf("default body: triangulated limb joints %.1f mm from the model's joints on average\n", 1000 * sum / n);
  EXPECT_LT(sum / n, 0.04);
}

}  // namespace
}  // namespace atu::vision
