// How well a track meets the video's landmarks, frame by frame: the check that tells a user,
// and the tracker, that a fit has gone wrong. The loss does not: a tracker that turned the body
// the wrong way round early can still settle ("converge") at a batch loss 10-25 times the
// usual, and its output then looks like a track (README, Tracking, the divergence guard).
//
// The measure is the median, over a frame's confident landmarks, of the image distance between
// the body's projected BlazePose points and the observed ones, in image heights: a median so
// that a few landmarks BlazePose misplaces (a hand behind the back) do not mark a frame, image
// heights so that it means the same at any working size.
#pragma once

#include <string>
#include <vector>

#include <torch/torch.h>

namespace atu::fit {

struct LandmarkFit {
  // (T) float32: each frame's median landmark distance, image heights; -1 where fewer than
  // kMinFitLandmarks landmarks are confident (the frame says nothing).
  torch::Tensor error;
  int measured = 0;                 // frames with a value
  double median = 0, p90 = 0, worst = 0;  // over those frames (0 when none)
  std::vector<int> poor;            // frames whose error exceeds the threshold, ascending
};

// Fewer confident landmarks than this and a frame is not measured.
constexpr int kMinFitLandmarks = 6;

// projected (T,33,2) float32 pixels, observed (T,33,3) float32 (x, y pixels, confidence), valid
// (33) float32 (1 where the body model has the landmark), image_height pixels; a landmark counts
// where confidence * valid >= min_confidence; a frame is poor beyond poor_threshold (image
// heights).
LandmarkFit measure_landmark_fit(const torch::Tensor& projected, const torch::Tensor& observed, const torch::Tensor& valid,
                                 double image_height, double poor_threshold, double min_confidence = 0.5);

// Ascending frame indices as runs: {3,4,5,9,12,13} -> "3-5, 9, 12-13"; at most max_runs runs,
// then ", ..." .
std::string frame_runs(const std::vector<int>& frames, int max_runs = 8);

}  // namespace atu::fit
