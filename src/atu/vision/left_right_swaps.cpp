#include "atu/vision/left_right_swaps.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>

namespace atu::vision {
namespace {

constexpr double kPi = 3.14159265358979323846;

bool in_half(int landmark, BodyHalf half) { return (landmark >= kFirstLowerLandmark) == (half == BodyHalf::kLower); }

// A torso line's heading about the vertical in both readings, and how much it says: its
// horizontal fraction (a line seen along the vertical has no heading), 0 when an end is
// not visible enough.
struct LineHeading {
  double as_read = 0, mirrored = 0;  // radians
  double weight = 0;
};

LineHeading line_heading(const PoseResult& frame, BodyHalf half, double min_visibility) {
  const auto [left, right] = torso_line(half);
  LineHeading h;
  const Eigen::Vector3d v = frame.world[left] - frame.world[right];
  const double length = v.norm();
  const double visibility = std::min(frame.landmarks[left].visibility, frame.landmarks[right].visibility);
  if (length < 1e-9 || visibility < min_visibility) return h;
  h.as_read = std::atan2(v.z(), v.x());
  h.mirrored = std::atan2(v.z(), -v.x());  // labels exchanged (-v), depth negated
  h.weight = std::hypot(v.x(), v.z()) / length;
  return h;
}

double wrapped(double radians) { return std::remainder(radians, 2 * kPi); }

// The frames of one half the best two-state path reads mirrored (Viterbi). A frame without
// a person breaks the chain: the states on either side are then unrelated.
std::vector<int> mirrored_frames(const std::vector<PoseResult>& frames, BodyHalf half, const LeftRightSwapOptions& o) {
  const int T = static_cast<int>(frames.size());
  const double sigma = o.heading_sigma_deg * kPi / 180;
  std::vector<LineHeading> line(T);
  for (int t = 0; t < T; ++t) {
    if (frames[t].found) line[t] = line_heading(frames[t], half, o.min_visibility);
  }
  const auto heading = [&](int t, int state) { return state ? line[t].mirrored : line[t].as_read; };
  std::vector<std::array<double, 2>> cost(T, {0.0, 0.0});
  std::vector<std::array<int, 2>> from(T, {0, 0});
  int previous = -1;  // the last frame with a person
  for (int t = 0; t < T; ++t) {
    if (!frames[t].found) continue;
    for (int s = 0; s < 2; ++s) {
      double best = std::numeric_limits<double>::infinity();
      for (int p = 0; p < 2; ++p) {
        double c = previous >= 0 ? cost[previous][p] : 0.0;
        if (previous >= 0 && previous == t - 1) {
          const double change = wrapped(heading(t, s) - heading(previous, p)) / sigma;
          c += std::min(line[t].weight, line[previous].weight) * change * change;
        }
        if (c < best) best = c, from[t][s] = p;
      }
      cost[t][s] = best + (s ? o.mirrored_frame_cost : 0.0);
    }
    previous = t;
  }
  std::vector<int> mirrored;
  if (previous < 0) return mirrored;
  int state = cost[previous][1] < cost[previous][0] ? 1 : 0;
  for (int t = previous; t >= 0; --t) {
    if (!frames[t].found) continue;
    if (state) mirrored.push_back(t);
    state = from[t][state];
  }
  std::reverse(mirrored.begin(), mirrored.end());
  return mirrored;
}

int runs_of(const std::vector<int>& frames) {
  int runs = 0;
  for (size_t i = 0; i < frames.size(); ++i) runs += i == 0 || frames[i] != frames[i - 1] + 1;
  return runs;
}

}  // namespace

void swap_left_right_labels(std::array<Landmark, 33>& landmarks) {
  for (const auto& pair : kLeftRightLandmarks) std::swap(landmarks[pair[0]], landmarks[pair[1]]);
}

void swap_left_right_labels(PoseResult& frame) {
  swap_left_right_labels(frame.landmarks);
  for (const auto& pair : kLeftRightLandmarks) std::swap(frame.world[pair[0]], frame.world[pair[1]]);
}

void mirror_reading(PoseResult& frame, BodyHalf half) {
  for (const auto& pair : kLeftRightLandmarks) {
    if (!in_half(pair[0], half)) continue;
    std::swap(frame.landmarks[pair[0]], frame.landmarks[pair[1]]);
    std::swap(frame.world[pair[0]], frame.world[pair[1]]);
  }
  // About the hips' midpoint, which the lower half's relabelling leaves where it is.
  const double world_hip_z = 0.5 * (frame.world[23].z() + frame.world[24].z());
  const double image_hip_z = 0.5 * (frame.landmarks[23].z + frame.landmarks[24].z);
  for (int k = 0; k < 33; ++k) {
    if (!in_half(k, half)) continue;
    frame.world[k].z() = 2 * world_hip_z - frame.world[k].z();
    frame.landmarks[k].z = 2 * image_hip_z - frame.landmarks[k].z;
  }
}

void mirror_reading(PoseResult& frame) {
  mirror_reading(frame, BodyHalf::kUpper);
  mirror_reading(frame, BodyHalf::kLower);
}

LeftRightSwapReport repair_left_right_swaps(std::vector<PoseResult>& frames, const LeftRightSwapOptions& o) {
  LeftRightSwapReport report;
  report.upper = mirrored_frames(frames, BodyHalf::kUpper, o);
  report.lower = mirrored_frames(frames, BodyHalf::kLower, o);
  for (int t : report.upper) mirror_reading(frames[t], BodyHalf::kUpper);
  for (int t : report.lower) mirror_reading(frames[t], BodyHalf::kLower);
  std::set_union(report.upper.begin(), report.upper.end(), report.lower.begin(), report.lower.end(),
                 std::back_inserter(report.mirrored));
  report.runs = runs_of(report.mirrored);
  return report;
}

}  // namespace atu::vision
