// What the tracker fits to, measured on a video: BlazePose landmarks per frame (tracked,
// One-Euro smoothed, as in the paper's preprocessing) and silhouettes by thresholding the
// white background the conditioning frame asks the video model to keep. Frames BlazePose
// reads mirrored are relabelled first.
#pragma once

#include <vector>

#include "atu/core/image.h"
#include "atu/fit/tracker.h"
#include "atu/vision/blazepose.h"
#include "atu/vision/left_right_swaps.h"

namespace atu::fit {

struct ObservationOptions {
  int background_threshold = 235;  // a pixel is background when all channels are above this
  double silhouette_scale = 0.5;   // silhouettes at this fraction of the working size
  double min_confidence = 0.3;     // landmarks below this visibility get confidence 0
  // Relabel the frames BlazePose reads mirrored (vision/left_right_swaps.h) before smoothing.
  bool repair_mirrored = true;
  vision::LeftRightSwapOptions mirrored;
};

struct ObservationReport {
  int frames = 0;
  int frames_without_person = 0;
  std::vector<int> missing;  // indices of frames without a person
  std::vector<int> mirrored;  // frames BlazePose read mirrored, relabelled
};

// frames: the video (any size with the camera's aspect ratio); camera: the working view, in
// the normalised frame. Landmarks are scaled from the frames' pixels to the camera's. Throws
// atu::Error (kBadValue) when the frames' aspect ratio differs from the camera's by > 2%.
TrackingObservations make_tracking_observations(const std::vector<Image>& frames, double fps, const render::Camera& camera,
                                                vision::BlazePose& pose, const ObservationOptions& options = {},
                                                ObservationReport* report = nullptr);

// Silhouette (h,w) float in [0,1] of a frame: the fraction of each cell's pixels that are
// not background (area downsampling of the thresholded mask).
torch::Tensor frame_silhouette(const Image& frame, int height, int width, int background_threshold);

// Grey level (h,w) float in [0,1] of a frame: the mean of its channels, area-downsampled.
torch::Tensor frame_intensity(const Image& frame, int height, int width);

}  // namespace atu::fit
