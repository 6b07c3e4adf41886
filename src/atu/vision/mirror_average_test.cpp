#include "atu/vision/mirror_average.h"

#include <gtest/gtest.h>

namespace atu::vision {
namespace {

// A front-facing body in the image: its left side at larger x (x right, y down), every
// landmark told apart by its visibility.
PoseResult front_reading(double shift_x) {
  PoseResult p;
  p.found = true;
  p.pose_flag = 0.9;
  for (int k = 0; k < 33; ++k) {
    const double side = k < 11 ? (k % 2 ? 1 : -1) * 5 : (k % 2 ? 1 : -1) * 20;  // odd landmarks are the left ones
    p.landmarks[k] = {200 + side + shift_x, 100.0 + 10 * k, 0.5 * k, 0.5 + 0.01 * k, 0.9};
    p.world[k] = {side / 400 + shift_x / 400, 0.01 * k, 0.001 * k};
  }
  p.roi_points = {Eigen::Vector2d(200 + shift_x, 330), Eigen::Vector2d(200 + shift_x, 60)};
  p.next_roi = BlazePose::roi_from_points(p.roi_points[0], p.roi_points[1]);
  return p;
}

TEST(MirrorAverage, AgreeingReadingsAreAveragedEverywhere) {
  PoseResult plain = front_reading(0);
  const PoseResult mirrored = front_reading(4);
  const std::array<bool, 2> averaged = average_mirrored_reading(plain, mirrored, 0.5);
  EXPECT_TRUE(averaged[0]);
  EXPECT_TRUE(averaged[1]);
  for (int k = 0; k < 33; ++k) {
    EXPECT_DOUBLE_EQ(plain.landmarks[k].x, front_reading(2).landmarks[k].x) << k;
    EXPECT_DOUBLE_EQ(plain.landmarks[k].y, mirrored.landmarks[k].y) << k;
    EXPECT_NEAR(plain.world[k].x(), front_reading(2).world[k].x(), 1e-12) << k;
    EXPECT_DOUBLE_EQ(plain.landmarks[k].visibility, mirrored.landmarks[k].visibility) << k;
  }
  EXPECT_NEAR(plain.next_roi.cx, 202, 1e-9);  // from the mean of the region points
  EXPECT_NEAR(plain.next_roi.width, mirrored.next_roi.width, 1e-9);
}

TEST(MirrorAverage, AHalfDrawnTogetherIsLeftAsRead) {
  PoseResult plain = front_reading(0);
  const PoseResult original = plain;
  PoseResult mirrored = front_reading(0);
  // As on the benchmark's rest pose: the mirrored hips 9 px apart with their labels crossed,
  // the legs drawn to the middle, and the upper body 3 px to the right.
  for (int k = 23; k < 33; ++k) mirrored.landmarks[k].x = 200 + (k % 2 ? -4.5 : 4.5);
  for (int k = 0; k < 23; ++k) mirrored.landmarks[k].x += 3;
  const std::array<bool, 2> averaged = average_mirrored_reading(plain, mirrored, 0.5);
  EXPECT_TRUE(averaged[0]);
  EXPECT_FALSE(averaged[1]);
  for (int k = 0; k < 23; ++k) EXPECT_DOUBLE_EQ(plain.landmarks[k].x, original.landmarks[k].x + 1.5) << k;
  for (int k = 23; k < 33; ++k) {
    EXPECT_DOUBLE_EQ(plain.landmarks[k].x, original.landmarks[k].x) << k;
    EXPECT_EQ(plain.world[k], original.world[k]) << k;
  }
  // The next region and the pose flag need both halves.
  EXPECT_DOUBLE_EQ(plain.next_roi.cx, original.next_roi.cx);
  EXPECT_DOUBLE_EQ(plain.pose_flag, original.pose_flag);
}

TEST(MirrorAverage, AHalfAtLessThanHalfItsWidthOrTurnedAwayDisagrees) {
  const PoseResult plain = front_reading(0);
  PoseResult other = front_reading(0);
  EXPECT_TRUE(halves_agree(plain, other, BodyHalf::kUpper));
  other.landmarks[11].x = 200 + 7.5, other.landmarks[12].x = 200 - 7.5;  // (15, -10) on (40, -10): 700 < 1700 / 2
  EXPECT_FALSE(halves_agree(plain, other, BodyHalf::kUpper));
  EXPECT_TRUE(halves_agree(plain, other, BodyHalf::kLower));
  std::swap(other.landmarks[23].x, other.landmarks[24].x);  // the hips' labels crossed
  EXPECT_FALSE(halves_agree(plain, other, BodyHalf::kLower));
  PoseResult degenerate = plain;  // a plain torso line of no length says nothing
  degenerate.landmarks[24] = degenerate.landmarks[23];
  EXPECT_FALSE(halves_agree(degenerate, plain, BodyHalf::kLower));
}

}  // namespace
}  // namespace atu::vision
