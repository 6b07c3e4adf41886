#include "atu/vision/left_right_swaps.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace atu::vision {
namespace {

constexpr double kPi = 3.14159265358979323846;

double radians(double degrees) { return degrees * kPi / 180; }

// A torso turned to heading h (the hip line's angle about the vertical in image-aligned
// axes: x right, y down, z away; 0 faces the camera), its face in front of it.
PoseResult torso_at(double heading_deg) {
  const double h = radians(heading_deg);
  const Eigen::Vector3d left(std::cos(h), 0, std::sin(h));     // the body's left
  const Eigen::Vector3d forward(std::sin(h), 0, -std::cos(h));  // where it faces (a rigid turn of left)
  const Eigen::Vector3d up(0, -1, 0);
  PoseResult p;
  p.found = true;
  for (int k = 0; k < 33; ++k) p.world[k] = 0.3 * up;  // the other points on the spine...
  p.world[0] = 0.65 * up + 0.1 * forward;               // ...but the nose in front of it
  for (int k = 1; k <= 10; ++k) p.world[k] = 0.6 * up + 0.08 * forward + (k % 2 ? 0.03 : -0.03) * left;
  p.world[23] = 0.1 * left, p.world[24] = -0.1 * left;
  p.world[11] = 0.5 * up + 0.18 * left, p.world[12] = 0.5 * up - 0.18 * left;
  p.world[25] = -0.4 * up + 0.1 * left + 0.05 * forward, p.world[26] = -0.4 * up - 0.1 * left;
  for (int k = 0; k < 33; ++k) {
    p.landmarks[k].x = 200 + 400 * p.world[k].x();
    p.landmarks[k].y = 300 + 400 * p.world[k].y();
    p.landmarks[k].z = 400 * p.world[k].z();
    p.landmarks[k].visibility = 0.9 + 0.001 * k;  // tells the labels apart
    p.landmarks[k].presence = 1;
  }
  return p;
}

double hip_heading_deg(const PoseResult& p) {
  const Eigen::Vector3d v = p.world[23] - p.world[24];
  return std::atan2(v.z(), v.x()) * 180 / kPi;
}

void expect_same(const PoseResult& a, const PoseResult& b, int frame) {
  for (int k = 0; k < 33; ++k) {
    EXPECT_NEAR((a.world[k] - b.world[k]).norm(), 0, 1e-9) << "frame " << frame << " landmark " << k;
    EXPECT_NEAR(a.landmarks[k].x, b.landmarks[k].x, 1e-9) << "frame " << frame << " landmark " << k;
    EXPECT_EQ(a.landmarks[k].visibility, b.landmarks[k].visibility) << "frame " << frame << " landmark " << k;
  }
}

TEST(LeftRightSwaps, MirroredReadingKeepsImagePositionsAndTurnsTheHeading) {
  const PoseResult truth = torso_at(-20);
  PoseResult m = truth;
  mirror_reading(m);
  EXPECT_NEAR(std::remainder(hip_heading_deg(m) - (180 - (-20)), 360.0), 0, 1e-9);
  // Every point keeps its image position, under the other label.
  EXPECT_NEAR(m.landmarks[24].x, truth.landmarks[23].x, 1e-9);
  EXPECT_NEAR(m.landmarks[11].y, truth.landmarks[12].y, 1e-9);
  EXPECT_EQ(m.landmarks[12].visibility, truth.landmarks[11].visibility);
  EXPECT_NEAR(m.world[0].x(), truth.world[0].x(), 1e-12);
  EXPECT_NEAR(m.world[0].z(), -truth.world[0].z(), 1e-12);  // the face now behind the hips
  mirror_reading(m);
  expect_same(m, truth, 0);
}

TEST(LeftRightSwaps, RelabelsAMirroredRunAndSingleFlickers) {
  // A walk slowly turning (0.5° per frame) with BlazePose's heading noise, read mirrored
  // in frames 20-34 (as on the benchmark's MakeHuman walk) and alone in frames 8 and 50.
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 3.0);
  std::vector<PoseResult> truth, read;
  for (int t = 0; t < 60; ++t) truth.push_back(torso_at(-10 - 0.5 * t + noise(rng)));
  read = truth;
  std::vector<int> mirrored = {8};
  for (int t = 20; t < 35; ++t) mirrored.push_back(t);
  mirrored.push_back(50);
  for (int t : mirrored) mirror_reading(read[t]);
  const LeftRightSwapReport report = repair_left_right_swaps(read);
  EXPECT_EQ(report.mirrored, mirrored);
  EXPECT_EQ(report.upper, mirrored);
  EXPECT_EQ(report.lower, mirrored);
  EXPECT_EQ(report.runs, 3);
  for (int t = 0; t < 60; ++t) expect_same(read[t], truth[t], t);
}

TEST(LeftRightSwaps, RelabelsOneHalfAlone) {
  // The shoulders read mirrored in frame 12 and the hips in frames 30-33, the other half right.
  std::vector<PoseResult> truth;
  for (int t = 0; t < 45; ++t) truth.push_back(torso_at(-5 + 0.3 * t));
  std::vector<PoseResult> read = truth;
  mirror_reading(read[12], BodyHalf::kUpper);
  for (int t = 30; t < 34; ++t) mirror_reading(read[t], BodyHalf::kLower);
  EXPECT_NEAR(read[12].world[23].x(), truth[12].world[23].x(), 1e-12);  // the hips untouched
  EXPECT_NEAR(read[12].world[11].x(), truth[12].world[12].x(), 1e-12);
  const LeftRightSwapReport report = repair_left_right_swaps(read);
  EXPECT_EQ(report.upper, std::vector<int>({12}));
  EXPECT_EQ(report.lower, std::vector<int>({30, 31, 32, 33}));
  EXPECT_EQ(report.mirrored, std::vector<int>({12, 30, 31, 32, 33}));
  EXPECT_EQ(report.runs, 2);
  for (int t = 0; t < 45; ++t) expect_same(read[t], truth[t], t);
}

TEST(LeftRightSwaps, LeavesARealTurnAlone) {
  // A spin: a whole revolution in 36 frames (10° per frame), through both profiles.
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, 3.0);
  std::vector<PoseResult> read;
  for (int t = 0; t < 72; ++t) read.push_back(torso_at(10.0 * t + noise(rng)));
  const std::vector<PoseResult> truth = read;
  const LeftRightSwapReport report = repair_left_right_swaps(read);
  EXPECT_TRUE(report.mirrored.empty()) << report.mirrored.size() << " frames relabelled, the first " << report.mirrored[0];
  for (int t = 0; t < 72; ++t) expect_same(read[t], truth[t], t);
}

TEST(LeftRightSwaps, AFrameWithoutPersonBreaksTheChainAndAnUnseenTorsoSaysNothing) {
  // Heading 0 before a frame without a person and its mirror (170°) after it: nothing links
  // the two, so BlazePose is trusted.
  std::vector<PoseResult> read;
  for (int t = 0; t < 10; ++t) read.push_back(torso_at(0));
  read.emplace_back();  // found = false
  for (int t = 0; t < 10; ++t) {
    read.push_back(torso_at(10));
    mirror_reading(read.back());
  }
  // A mirrored frame whose torso is not visible carries no heading: left as read.
  PoseResult unseen = torso_at(10);
  mirror_reading(unseen);
  for (int k : {11, 12, 23, 24}) unseen.landmarks[k].visibility = 0.1;
  read.insert(read.begin() + 5, unseen);
  const std::vector<PoseResult> before = read;
  const LeftRightSwapReport report = repair_left_right_swaps(read);
  EXPECT_TRUE(report.mirrored.empty());
  for (size_t t = 0; t < read.size(); ++t) {
    if (read[t].found) expect_same(read[t], before[t], static_cast<int>(t));
  }
  std::vector<PoseResult> nobody(4);
  EXPECT_TRUE(repair_left_right_swaps(nobody).mirrored.empty());
  std::vector<PoseResult> none;
  EXPECT_TRUE(repair_left_right_swaps(none).mirrored.empty());
}

}  // namespace
}  // namespace atu::vision
