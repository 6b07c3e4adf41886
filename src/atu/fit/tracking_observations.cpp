#include "atu/fit/tracking_observations.h"

#include <cmath>

#include "atu/core/error.h"
#include "atu/core/log.h"
#include "atu/core/progress.h"
#include "atu/vision/landmark_smoother.h"
#include "atu/vision/left_right_swaps.h"

namespace atu::fit {

namespace {

// Area downsampling of a per-pixel value of the frame to height x width cells.
template <typename PixelValue>
torch::Tensor area_average(const Image& frame, int height, int width, PixelValue value) {
  torch::Tensor out = torch::zeros({height, width});
  torch::Tensor count = torch::zeros({height, width});
  auto o = out.accessor<float, 2>();
  auto c = count.accessor<float, 2>();
  for (int y = 0; y < frame.height; ++y) {
    const int ty = std::min(height - 1, static_cast<int>(static_cast<int64_t>(y) * height / frame.height));
    for (int x = 0; x < frame.width; ++x) {
      const int tx = std::min(width - 1, static_cast<int>(static_cast<int64_t>(x) * width / frame.width));
      o[ty][tx] += value(frame.at(x, y));
      c[ty][tx] += 1.0f;
    }
  }
  return out / count.clamp_min(1.0f);
}

}  // namespace

torch::Tensor frame_silhouette(const Image& frame, int height, int width, int threshold) {
  const int channels = std::min(3, frame.channels);
  return area_average(frame, height, width, [&](const uint8_t* p) {
    bool background = true;
    for (int k = 0; k < channels; ++k) background = background && p[k] > threshold;
    return background ? 0.0f : 1.0f;
  });
}

torch::Tensor frame_intensity(const Image& frame, int height, int width) {
  const int channels = std::min(3, frame.channels);
  return area_average(frame, height, width, [&](const uint8_t* p) {
    float sum = 0;
    for (int k = 0; k < channels; ++k) sum += p[k];
    return sum / (255.0f * channels);
  });
}

TrackingObservations make_tracking_observations(const std::vector<Image>& frames, double fps, const render::Camera& camera,
                                                vision::BlazePose& pose, const ObservationOptions& o,
                                                ObservationReport* report) {
  if (frames.empty()) fail(ErrorCode::kBadValue, "tracking", "", "the video has no frames");
  const Image& first = frames.front();
  const double aspect = static_cast<double>(first.width) / first.height;
  const double camera_aspect = static_cast<double>(camera.width) / camera.height;
  if (std::abs(aspect / camera_aspect - 1) > 0.02) {
    fail(ErrorCode::kBadValue, "tracking", "",
         "the video is {}x{} (aspect {:.3f}) but the conditioning camera is {}x{} (aspect {:.3f}): the video model must "
         "keep the first frame's aspect ratio (or pass the camera it was made with, --camera)",
         first.width, first.height, aspect, camera.width, camera.height, camera_aspect);
  }
  TrackingObservations obs;
  obs.camera = camera;
  obs.fps = fps;
  const int T = static_cast<int>(frames.size());
  const int sil_w = std::max(8, static_cast<int>(std::lround(camera.width * o.silhouette_scale)));
  const int sil_h = std::max(8, static_cast<int>(std::lround(camera.height * o.silhouette_scale)));
  obs.landmarks = torch::zeros({T, 33, 3});
  obs.world_landmarks = torch::zeros({T, 33, 3});
  obs.silhouettes = torch::zeros({T, sil_h, sil_w});
  obs.intensity = torch::zeros({T, sil_h, sil_w});
  ObservationReport r;
  r.frames = T;
  // BlazePose on every frame first: the left/right repair looks at the whole video.
  std::vector<vision::PoseResult> poses;
  poses.reserve(T);
  pose.reset_tracking();
  Progress progress("landmarks and silhouettes", T);
  for (int t = 0; t < T; ++t) {
    const Image& frame = frames[t];
    if (frame.width != first.width || frame.height != first.height) {
      fail(ErrorCode::kBadValue, "tracking", "", "frame {} is {}x{}, frame 0 {}x{}", t, frame.width, frame.height,
           first.width, first.height);
    }
    poses.push_back(pose.track(frame));
    obs.silhouettes[t] = frame_silhouette(frame, sil_h, sil_w, o.background_threshold);
    obs.intensity[t] = frame_intensity(frame, sil_h, sil_w);
    progress.advance();
  }
  progress.finish();
  if (o.repair_mirrored) {
    const vision::LeftRightSwapReport swaps = vision::repair_left_right_swaps(poses, o.mirrored);
    r.mirrored = swaps.mirrored;
    if (!swaps.mirrored.empty()) {
      spdlog::info("tracking: BlazePose read the body mirrored (left for right, back for front) in {} frames ({} runs; the "
                   "upper half in {}, the lower in {}); relabelled",
                   swaps.mirrored.size(), swaps.runs, swaps.upper.size(), swaps.lower.size());
    }
  }
  vision::LandmarkSmoother smoother;
  // BlazePose's metric landmarks jitter in depth from frame to frame; the same One-Euro filter
  // as the image landmarks' (those are in ROI sizes, these in metres: about one body either way).
  std::vector<vision::OneEuroFilter> world_filters(33 * 3, vision::OneEuroFilter(vision::OneEuroParameters{}));
  auto lm = obs.landmarks.accessor<float, 3>();
  auto world = obs.world_landmarks.accessor<float, 3>();
  const double sx = static_cast<double>(camera.width) / first.width, sy = static_cast<double>(camera.height) / first.height;
  for (int t = 0; t < T; ++t) {
    const vision::PoseResult& p = poses[t];
    const auto smoothed = smoother.smooth(p, t / fps);
    if (p.found) {
      for (int k = 0; k < 33; ++k) {
        lm[t][k][0] = static_cast<float>(smoothed[k].x * sx);
        lm[t][k][1] = static_cast<float>(smoothed[k].y * sy);
        lm[t][k][2] = smoothed[k].visibility >= o.min_confidence ? static_cast<float>(smoothed[k].visibility) : 0.0f;
        for (int c = 0; c < 3; ++c) world[t][k][c] = static_cast<float>(world_filters[k * 3 + c].filter(p.world[k][c], t / fps));
      }
    } else {
      for (vision::OneEuroFilter& f : world_filters) f.reset();
      ++r.frames_without_person;
      r.missing.push_back(t);
    }
  }
  if (r.frames_without_person > 0) {
    spdlog::warn("tracking: no person found in {} of {} frames; their landmark term is dropped (silhouettes still used)",
                 r.frames_without_person, T);
  }
  if (report) *report = r;
  return obs;
}

}  // namespace atu::fit
