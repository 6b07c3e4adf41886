#include "atu/eval/tracking_metrics.h"

#include <cmath>

#include <gtest/gtest.h>

#include "atu/body/rotation.h"

namespace atu::eval {
namespace {

TEST(TrackingMetrics, RootRelativeProcrustesAndAcceleration) {
  torch::manual_seed(3);
  const torch::Tensor gt = torch::randn({10, 24, 3}, torch::kFloat64);
  // A translated copy: no error once the pelvis is subtracted.
  MotionErrors e = motion_errors(gt + 5.0, gt, gt + 5.0, gt, 30);
  EXPECT_LT(e.mpjpe, 1e-12);
  EXPECT_LT(e.pve, 1e-12);
  EXPECT_LT(e.accel, 1e-9);
  // A rotated, scaled copy: MPJPE sees it, PA-MPJPE does not.
  const torch::Tensor R = body::axis_angle_to_matrix(torch::tensor({{0.0, 0.5, 0.0}}, torch::kFloat64))[0];
  const torch::Tensor turned = 1.3 * torch::matmul(gt, R.t());
  e = motion_errors(turned, gt, {}, {}, 30);
  EXPECT_GT(e.mpjpe, 0.1);
  EXPECT_LT(e.pa_mpjpe, 1e-9);
  // One joint of one frame off by 1 cm: its second differences are off by 1, 2, 1 cm in
  // three of the 8 triples, over 24 joints.
  torch::Tensor bumped = gt.clone();
  bumped[4][20].add_(torch::tensor({0.01, 0.0, 0.0}, torch::kFloat64));
  e = motion_errors(bumped, gt, {}, {}, 30);
  EXPECT_NEAR(e.accel_mm_per_frame2, 1000 * 0.04 / (8 * 24), 1e-9);
  EXPECT_NEAR(e.accel, 0.04 / (8 * 24) * 900, 1e-9);
  EXPECT_NEAR(e.mpjpe, 0.01 / (10 * 24), 1e-12);
  // A still track of that motion: its acceleration error is the truth's own acceleration.
  const torch::Tensor still = gt.slice(0, 0, 1).expand_as(gt).contiguous();
  e = motion_errors(still, gt, {}, {}, 30);
  EXPECT_EQ(e.tracked_accel, 0.0);
  EXPECT_GT(e.truth_accel, 1.0);
  EXPECT_NEAR(e.accel, e.truth_accel, 1e-9);
  // A whole frame shifted (pelvis too) is no error: the metrics are root-relative, as WHAM's.
  torch::Tensor shifted = gt.clone();
  shifted[4].add_(0.01);
  EXPECT_LT(motion_errors(shifted, gt, {}, {}, 30).accel, 1e-9);
}

TEST(TrackingMetrics, SplitsTheJointErrorIntoDepthAndImagePlane) {
  torch::manual_seed(4);
  const torch::Tensor gt = torch::randn({6, 24, 3}, torch::kFloat64);
  // A camera turned 90 degrees about y: its depth axis is the world's x (up to sign).
  const torch::Tensor cam_from_world = body::axis_angle_to_matrix(torch::tensor({{0.0, M_PI / 2, 0.0}}, torch::kFloat64))[0];
  torch::Tensor moved = gt.clone();
  moved.select(1, 5).select(1, 0).add_(0.03);  // joint 5 moves 3 cm along world x in every frame
  MotionErrors e = motion_errors(moved, gt, {}, {}, 30, 0, cam_from_world);
  EXPECT_NEAR(e.depth_error, 0.03 / 24, 1e-9);
  EXPECT_NEAR(e.image_plane_error, 0.0, 1e-9);
  EXPECT_NEAR(e.first_frame_mpjpe, 0.03 / 24, 1e-12);
  moved = gt.clone();
  moved.select(1, 5).select(1, 1).add_(0.03);  // along y: in the image plane
  e = motion_errors(moved, gt, {}, {}, 30, 0, cam_from_world);
  EXPECT_NEAR(e.depth_error, 0.0, 1e-9);
  EXPECT_NEAR(e.image_plane_error, 0.03 / 24, 1e-9);
  // Without a camera the split is not computed.
  EXPECT_EQ(motion_errors(moved, gt, {}, {}, 30).depth_error, 0.0);
}

}  // namespace
}  // namespace atu::eval
