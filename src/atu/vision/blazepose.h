// MediaPipe BlazePose in C++: the person detector, the region of interest it implies, the
// landmark model on a rotated crop, and video tracking that carries the region from frame
// to frame. Constants are MediaPipe's (pose_detection_cpu.pbtxt, pose_detection_to_roi.pbtxt,
// pose_landmark_cpu.pbtxt); see ../shared/design/blazepose-notes.md.
#pragma once

#include <array>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "atu/core/image.h"
#include "atu/core/matrix_types.h"

namespace atu::vision {

class TfLiteInterpreter;

// A rotated rectangle in pixels: centre, size and rotation (radians; image y points down,
// positive rotation turns the rectangle's x axis towards +y). All pixel coordinates in this
// API use atu's convention, pixel i covering [i, i+1); MediaPipe's (pixel centres at
// integers) is half a pixel less.
struct RotatedRect {
  double cx = 0, cy = 0, width = 0, height = 0, rotation = 0;
};

struct Detection {
  double score = 0;
  double xmin = 0, ymin = 0, width = 0, height = 0;  // box, pixels
  std::array<Eigen::Vector2d, 4> keypoints;          // pixels: hip centre, full-body point, shoulder centre, upper-body point
};

struct Landmark {
  double x = 0, y = 0, z = 0;  // pixels (z in the same scale as x, relative to the hips)
  double visibility = 0, presence = 0;
};

struct PoseResult {
  bool found = false;       // a person was tracked or detected in this frame
  double pose_flag = 0;     // the landmark model's own presence score
  RotatedRect roi;         // the region the landmark model saw
  RotatedRect next_roi;    // the region for the next video frame (auxiliary landmarks 33, 34)
  std::array<Eigen::Vector2d, 2> roi_points;  // pixels: those two landmarks (hips, scale point), next_roi's source
  std::optional<Detection> detection;  // set when the detector ran on this frame
  std::array<Landmark, 33> landmarks;
  std::array<Eigen::Vector3d, 33> world;  // metres, hip-centred, image-aligned axes
  Image segmentation;                      // 1 channel, image size, 0..255 (when requested)
};

struct BlazePoseOptions {
  std::string model = "full";      // lite, full or heavy
  double min_detection = 0.5;      // detector score threshold
  double min_tracking = 0.5;       // pose flag below which tracking re-detects
  bool segmentation = false;       // warp the segmentation mask back to the image
  bool refine_with_heatmap = true;
  // Run the landmark model a second time on the crop mirrored and average the two readings
  // (labels exchanged back; mirror_average.h): test-time augmentation at twice the landmark
  // model's cost. Off by default, which is MediaPipe's pipeline.
  bool mirror_average = false;
};

class BlazePose {
 public:
  // Loads the models (throws atu::Error with the install command when they are missing).
  explicit BlazePose(const BlazePoseOptions& options = {});
  ~BlazePose();

  // One image, detector first.
  PoseResult detect(const Image& rgb);
  // The next video frame: tracks from the previous frame's landmarks, re-detects when lost.
  PoseResult track(const Image& rgb);
  void reset_tracking() { previous_roi_.reset(); }

  // The stages, exposed for tests and tools.
  std::vector<Detection> run_detector(const Image& rgb) const;
  // Detector outputs (1,2254,12) and (1,2254,1) of an input that shows `frame` of the image
  // -> detections in image pixels, after the score threshold and weighted NMS.
  std::vector<Detection> decode_detections(const std::vector<torch::Tensor>& outputs, const RotatedRect& frame) const;
  const TfLiteInterpreter& detector() const { return *detector_; }
  PoseResult run_landmarks(const Image& rgb, const RotatedRect& roi) const;
  static RotatedRect roi_from_points(const Eigen::Vector2d& centre, const Eigen::Vector2d& scale_point);

 private:
  BlazePoseOptions options_;
  std::unique_ptr<TfLiteInterpreter> detector_;
  std::unique_ptr<TfLiteInterpreter> landmarker_;
  std::vector<Eigen::Vector2d> anchors_;
  std::optional<RotatedRect> previous_roi_;
};

// SSD anchors of the pose detector (2254 centres in [0,1]^2).
std::vector<Eigen::Vector2d> pose_detector_anchors();

// Samples the rotated rectangle of rgb (MediaPipe's pixel convention) into out_w x out_h,
// RGB values in [0,1], bilinear. replicate_border: clamp to the image (landmark crops);
// otherwise zero outside it. Returns (out_h, out_w, 3) floats, row-major.
std::vector<float> crop_rotated(const Image& rgb, const RotatedRect& rect, int out_w, int out_h, bool replicate_border);

}  // namespace atu::vision
