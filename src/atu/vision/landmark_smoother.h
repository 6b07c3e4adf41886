// Smoothing of video landmarks with One-Euro filters (one per landmark coordinate), on
// coordinates divided by the body's scale (the ROI size) so the parameters do not depend on
// the image size. Frames without a person reset the filters.
#pragma once

#include <array>
#include <vector>

#include "atu/vision/blazepose.h"
#include "atu/vision/one_euro_filter.h"

namespace atu::vision {

class LandmarkSmoother {
 public:
  explicit LandmarkSmoother(const OneEuroParameters& parameters = {});
  // Smoothed copy of the frame's landmarks at time t (seconds).
  std::array<Landmark, 33> smooth(const PoseResult& frame, double t);

 private:
  OneEuroParameters parameters_;
  std::vector<OneEuroFilter> filters_;  // 33 x (x, y, z)
};

// Draws the landmarks and the BlazePose skeleton onto rgb (visible landmarks only).
void draw_pose(Image& rgb, const std::array<Landmark, 33>& landmarks, double min_visibility = 0.5);

}  // namespace atu::vision
