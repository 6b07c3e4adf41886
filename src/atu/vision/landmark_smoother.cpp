#include "atu/vision/landmark_smoother.h"

#include <algorithm>
#include <cmath>

namespace atu::vision {

LandmarkSmoother::LandmarkSmoother(const OneEuroParameters& parameters)
    : parameters_(parameters), filters_(33 * 3, OneEuroFilter(parameters)) {}

std::array<Landmark, 33> LandmarkSmoother::smooth(const PoseResult& frame, double t) {
  if (!frame.found) {
    for (auto& f : filters_) f.reset();
    return frame.landmarks;
  }
  const double scale = std::max(1.0, 0.5 * (frame.roi.width + frame.roi.height));
  std::array<Landmark, 33> out = frame.landmarks;
  for (int k = 0; k < 33; ++k) {
    out[k].x = filters_[3 * k].filter(frame.landmarks[k].x / scale, t) * scale;
    out[k].y = filters_[3 * k + 1].filter(frame.landmarks[k].y / scale, t) * scale;
    out[k].z = filters_[3 * k + 2].filter(frame.landmarks[k].z / scale, t) * scale;
  }
  return out;
}

void draw_pose(Image& rgb, const std::array<Landmark, 33>& lm, double min_visibility) {
  static const int kBones[][2] = {{11, 12}, {11, 13}, {13, 15}, {12, 14}, {14, 16}, {11, 23}, {12, 24}, {23, 24},
                                  {23, 25}, {25, 27}, {27, 29}, {29, 31}, {27, 31}, {24, 26}, {26, 28}, {28, 30},
                                  {30, 32}, {28, 32}, {15, 17}, {15, 19}, {15, 21}, {16, 18}, {16, 20}, {16, 22},
                                  {0, 2}, {0, 5}, {2, 7}, {5, 8}, {9, 10}};
  const int radius = std::max(2, std::min(rgb.width, rgb.height) / 150);
  auto put = [&](int x, int y, const uint8_t* color) {
    if (x < 0 || y < 0 || x >= rgb.width || y >= rgb.height) return;
    uint8_t* p = rgb.at(x, y);
    for (int c = 0; c < std::min(3, rgb.channels); ++c) p[c] = color[c];
  };
  const uint8_t line[3] = {40, 200, 60}, left[3] = {230, 120, 20}, right[3] = {30, 110, 230}, mid[3] = {220, 30, 30};
  for (const auto& bone : kBones) {
    const Landmark &a = lm[bone[0]], &b = lm[bone[1]];
    if (a.visibility < min_visibility || b.visibility < min_visibility) continue;
    const int steps = static_cast<int>(std::hypot(b.x - a.x, b.y - a.y)) + 1;
    for (int s = 0; s <= steps; ++s) {
      const double t = static_cast<double>(s) / steps;
      const int x = static_cast<int>(a.x + t * (b.x - a.x)), y = static_cast<int>(a.y + t * (b.y - a.y));
      for (int d = -radius / 2; d <= radius / 2; ++d) {
        put(x + d, y, line);
        put(x, y + d, line);
      }
    }
  }
  for (int k = 0; k < 33; ++k) {
    if (lm[k].visibility < min_visibility) continue;
    const uint8_t* color = k == 0 ? mid : (k % 2 == 1 ? left : right);
    for (int dy = -radius; dy <= radius; ++dy)
      for (int dx = -radius; dx <= radius; ++dx)
        if (dx * dx + dy * dy <= radius * radius) put(static_cast<int>(lm[k].x) + dx, static_cast<int>(lm[k].y) + dy, color);
  }
}

}  // namespace atu::vision
