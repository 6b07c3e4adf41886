#include "atu/vision/blazepose.h"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>

#include "atu/core/error.h"
#include "atu/vision/mirror_average.h"
#include "atu/vision/model_files.h"
#include "atu/vision/tflite_interpreter.h"

namespace atu::vision {
namespace {

constexpr int kDetectorSize = 224;
constexpr int kLandmarkSize = 256;
constexpr int kHeatmapSize = 64;
constexpr int kLandmarkCount = 39;  // 33 pose landmarks + 6 auxiliary (33, 34 give the next ROI)
constexpr double kRoiScale = 1.25;
constexpr double kNmsIou = 0.3;

double sigmoid(double x) { return 1.0 / (1.0 + std::exp(-x)); }

double normalize_angle(double a) { return a - 2 * M_PI * std::floor((a + M_PI) / (2 * M_PI)); }

Eigen::Vector2d rect_point(const RotatedRect& r, double u, double v) {
  // (u, v) in [0,1]^2 of the rectangle -> image pixels.
  const double a = (u - 0.5) * r.width, b = (v - 0.5) * r.height;
  const double c = std::cos(r.rotation), s = std::sin(r.rotation);
  return {r.cx + c * a - s * b, r.cy + s * a + c * b};
}

double iou(const Detection& a, const Detection& b) {
  const double x0 = std::max(a.xmin, b.xmin), y0 = std::max(a.ymin, b.ymin);
  const double x1 = std::min(a.xmin + a.width, b.xmin + b.width), y1 = std::min(a.ymin + a.height, b.ymin + b.height);
  const double inter = std::max(0.0, x1 - x0) * std::max(0.0, y1 - y0);
  const double uni = a.width * a.height + b.width * b.height - inter;
  return uni > 0 ? inter / uni : 0.0;
}

std::vector<Detection> weighted_nms(std::vector<Detection> candidates) {
  std::sort(candidates.begin(), candidates.end(), [](const Detection& a, const Detection& b) { return a.score > b.score; });
  std::vector<Detection> out;
  while (!candidates.empty()) {
    const Detection top = candidates.front();
    std::vector<Detection> rest;
    double total = 0;
    Detection merged = top;
    merged.xmin = merged.ymin = merged.width = merged.height = 0;
    for (auto& k : merged.keypoints) k.setZero();
    for (const Detection& d : candidates) {
      if (iou(top, d) > kNmsIou) {
        total += d.score;
        merged.xmin += d.score * d.xmin;
        merged.ymin += d.score * d.ymin;
        merged.width += d.score * d.width;
        merged.height += d.score * d.height;
        for (int k = 0; k < 4; ++k) merged.keypoints[k] += d.score * d.keypoints[k];
      } else {
        rest.push_back(d);
      }
    }
    merged.xmin /= total;
    merged.ymin /= total;
    merged.width /= total;
    merged.height /= total;
    for (auto& k : merged.keypoints) k /= total;
    merged.score = top.score;
    out.push_back(merged);
    candidates.swap(rest);
  }
  return out;
}

torch::Tensor to_input(const std::vector<float>& crop, int size, double scale, double offset) {
  return (torch::from_blob(const_cast<float*>(crop.data()), {1, size, size, 3}).clone() * scale + offset);
}

}  // namespace

std::vector<Eigen::Vector2d> pose_detector_anchors() {
  // MediaPipe's SsdAnchorsCalculator: 5 layers, strides 8, 16, 32, 32, 32; layers with the
  // same stride share a feature map; 2 anchors per layer and cell (aspect 1 and the
  // interpolated scale), fixed size, offset 0.5.
  const int strides[5] = {8, 16, 32, 32, 32};
  std::vector<Eigen::Vector2d> anchors;
  int layer = 0;
  while (layer < 5) {
    int last = layer;
    while (last + 1 < 5 && strides[last + 1] == strides[layer]) ++last;
    const int per_cell = 2 * (last - layer + 1);
    const int fm = static_cast<int>(std::ceil(static_cast<double>(kDetectorSize) / strides[layer]));
    for (int y = 0; y < fm; ++y) {
      for (int x = 0; x < fm; ++x) {
        for (int k = 0; k < per_cell; ++k) anchors.emplace_back((x + 0.5) / fm, (y + 0.5) / fm);
      }
    }
    layer = last + 1;
  }
  return anchors;
}

std::vector<float> crop_rotated(const Image& rgb, const RotatedRect& rect, int out_w, int out_h, bool replicate_border) {
  // MediaPipe's ImageToTensor on CPU is OpenCV's warpAffine of the 8-bit image: output pixel
  // (i, j) samples the rectangle at (i / out_w, j / out_h), in coordinates where image pixel
  // k has its centre at k; positions are rounded to 1/32 pixel and results to 8 bits. atu
  // does the same, which reproduces MediaPipe's regions and landmarks to a pixel.
  std::vector<float> out(static_cast<size_t>(out_w) * out_h * 3, 0.0f);
  const double c = std::cos(rect.rotation), s = std::sin(rect.rotation);
  const int w = rgb.width, h = rgb.height, ch = rgb.channels;
  auto pixel = [&](int x, int y, int k) -> float {
    if (replicate_border) {
      x = std::clamp(x, 0, w - 1);
      y = std::clamp(y, 0, h - 1);
    } else if (x < 0 || y < 0 || x >= w || y >= h) {
      return 0.0f;
    }
    return rgb.at(x, y)[ch == 1 ? 0 : k];
  };
  for (int j = 0; j < out_h; ++j) {
    for (int i = 0; i < out_w; ++i) {
      const double a = (static_cast<double>(i) / out_w - 0.5) * rect.width, b = (static_cast<double>(j) / out_h - 0.5) * rect.height;
      const double sx = std::round((rect.cx + c * a - s * b) * 32) / 32, sy = std::round((rect.cy + s * a + c * b) * 32) / 32;
      const int x0 = static_cast<int>(std::floor(sx)), y0 = static_cast<int>(std::floor(sy));
      const float fx = static_cast<float>(sx - x0), fy = static_cast<float>(sy - y0);
      float* o = &out[(static_cast<size_t>(j) * out_w + i) * 3];
      for (int k = 0; k < 3; ++k) {
        const float top = pixel(x0, y0, k) * (1 - fx) + pixel(x0 + 1, y0, k) * fx;
        const float bottom = pixel(x0, y0 + 1, k) * (1 - fx) + pixel(x0 + 1, y0 + 1, k) * fx;
        o[k] = std::round(top * (1 - fy) + bottom * fy) / 255.0f;
      }
    }
  }
  return out;
}

BlazePose::BlazePose(const BlazePoseOptions& options) : options_(options) {
  detector_ = std::make_unique<TfLiteInterpreter>(load_tflite(detector_model_path()));
  landmarker_ = std::make_unique<TfLiteInterpreter>(load_tflite(landmark_model_path(options.model)));
  anchors_ = pose_detector_anchors();
  if (static_cast<int>(anchors_.size()) != detector_->output_shape(0)[1]) {
    fail(ErrorCode::kBadFormat, "landmarks", detector_->model().source, "detector has {} boxes, atu's anchors are {}",
         detector_->output_shape(0)[1], anchors_.size());
  }
}

BlazePose::~BlazePose() = default;

RotatedRect BlazePose::roi_from_points(const Eigen::Vector2d& centre, const Eigen::Vector2d& scale_point) {
  RotatedRect r;
  r.cx = centre.x();
  r.cy = centre.y();
  const double size = 2.0 * (scale_point - centre).norm() * kRoiScale;
  r.width = r.height = size;
  // The body axis (centre -> scale point) turned upright: target angle 90 degrees.
  r.rotation = normalize_angle(M_PI / 2 - std::atan2(-(scale_point.y() - centre.y()), scale_point.x() - centre.x()));
  return r;
}

// atu's pixel convention (pixel i covers [i, i+1)) and MediaPipe's (pixel i's centre at i)
// differ by half a pixel; the public functions speak atu's.
namespace {
constexpr double kToAtu = 0.5;

RotatedRect shifted(RotatedRect r, double by) {
  r.cx += by;
  r.cy += by;
  return r;
}
}  // namespace

std::vector<Detection> BlazePose::run_detector(const Image& rgb) const {
  if (rgb.width < 1 || rgb.height < 1) return {};
  // Letterbox: the whole image in a square, padding 0 (-1 after scaling to [-1, 1]).
  RotatedRect full;
  full.cx = rgb.width / 2.0;
  full.cy = rgb.height / 2.0;
  full.width = full.height = std::max(rgb.width, rgb.height);
  // In MediaPipe's convention the whole image is the normalised rectangle (0.5, 0.5, 1, 1).
  const std::vector<float> crop = crop_rotated(rgb, full, kDetectorSize, kDetectorSize, false);
  std::vector<Detection> detections = decode_detections(detector_->run({to_input(crop, kDetectorSize, 2.0, -1.0)}), full);
  for (Detection& d : detections) {
    d.xmin += kToAtu;
    d.ymin += kToAtu;
    for (auto& k : d.keypoints) k += Eigen::Vector2d::Constant(kToAtu);
  }
  return detections;
}

std::vector<Detection> BlazePose::decode_detections(const std::vector<torch::Tensor>& out, const RotatedRect& full) const {
  const torch::Tensor raw = out[0][0].contiguous(), logits = out[1][0].contiguous();
  const auto r = raw.accessor<float, 2>();
  const auto l = logits.accessor<float, 2>();
  std::vector<Detection> candidates;
  for (size_t a = 0; a < anchors_.size(); ++a) {
    const double score = sigmoid(std::clamp<double>(l[a][0], -100.0, 100.0));
    if (score < options_.min_detection) continue;
    auto to_pixels = [&](double u, double v) { return rect_point(full, u, v); };
    const Eigen::Vector2d centre = to_pixels(r[a][0] / kDetectorSize + anchors_[a].x(), r[a][1] / kDetectorSize + anchors_[a].y());
    Detection d;
    d.score = score;
    d.width = r[a][2] / kDetectorSize * full.width;
    d.height = r[a][3] / kDetectorSize * full.height;
    d.xmin = centre.x() - d.width / 2;
    d.ymin = centre.y() - d.height / 2;
    for (int k = 0; k < 4; ++k) {
      d.keypoints[k] = to_pixels(r[a][4 + 2 * k] / kDetectorSize + anchors_[a].x(), r[a][5 + 2 * k] / kDetectorSize + anchors_[a].y());
    }
    candidates.push_back(d);
  }
  return weighted_nms(candidates);
}

namespace {

// One pass of the landmark model over `roi` (MediaPipe's pixel convention). mirrored: the crop
// is read right to left (a rectangle of negative width), so the model sees the person mirrored;
// its labels are then exchanged and its metric x negated, which gives the unmirrored reading
// again, from an input whose errors are partly independent of the plain crop's. The
// region for the next frame comes from the auxiliary landmarks 33 (hips) and 34 (scale point).
PoseResult landmark_pass(const TfLiteInterpreter& landmarker, const BlazePoseOptions& options, const Image& rgb,
                         RotatedRect roi, bool mirrored) {
  const double crop_size = roi.width;
  if (mirrored) roi.width = -roi.width;
  PoseResult result;
  const std::vector<float> crop = crop_rotated(rgb, roi, kLandmarkSize, kLandmarkSize, true);
  const std::vector<torch::Tensor> out = landmarker.run({to_input(crop, kLandmarkSize, 1.0, 0.0)});
  const torch::Tensor raw = out[0].reshape({kLandmarkCount, 5}).contiguous();
  const auto r = raw.accessor<float, 2>();
  result.pose_flag = out[1].reshape(-1)[0].item<double>();
  result.found = result.pose_flag >= options.min_tracking;

  const torch::Tensor heatmap = torch::sigmoid(out[3][0]).contiguous();  // (64, 64, 39)
  const auto hm = heatmap.accessor<float, 3>();
  const torch::Tensor world = out[4].reshape({kLandmarkCount, 3}).contiguous();
  const auto wr = world.accessor<float, 2>();
  const double c = std::cos(roi.rotation), s = std::sin(roi.rotation);
  std::array<Eigen::Vector2d, kLandmarkCount> normalized;
  for (int k = 0; k < kLandmarkCount; ++k) {
    double x = r[k][0] / kLandmarkSize, y = r[k][1] / kLandmarkSize;
    if (options.refine_with_heatmap) {
      // MediaPipe's RefineLandmarksFromHeatmap: 7x7 window, weighted by sigmoid confidence.
      const int cx = static_cast<int>(x * kHeatmapSize), cy = static_cast<int>(y * kHeatmapSize);
      if (cx >= 0 && cy >= 0 && cx < kHeatmapSize && cy < kHeatmapSize) {
        double sum = 0, wx = 0, wy = 0, best = 0;
        for (int row = std::max(0, cy - 3); row < std::min(kHeatmapSize, cy + 4); ++row) {
          for (int col = std::max(0, cx - 3); col < std::min(kHeatmapSize, cx + 4); ++col) {
            const double conf = hm[row][col][k];
            sum += conf;
            best = std::max(best, conf);
            wx += col * conf;
            wy += row * conf;
          }
        }
        if (best >= 0.5 && sum > 0) {
          x = wx / kHeatmapSize / sum;
          y = wy / kHeatmapSize / sum;
        }
      }
    }
    normalized[k] = {x, y};
    if (k >= 33) continue;
    Landmark& lm = result.landmarks[k];
    const Eigen::Vector2d p = rect_point(roi, x, y);
    lm.x = p.x() + kToAtu;
    lm.y = p.y() + kToAtu;
    lm.z = r[k][2] / kLandmarkSize * crop_size;
    lm.visibility = sigmoid(r[k][3]);
    lm.presence = sigmoid(r[k][4]);
    const double wx = mirrored ? -wr[k][0] : wr[k][0];
    result.world[k] = {c * wx - s * wr[k][1], s * wx + c * wr[k][1], wr[k][2]};
  }
  for (int k = 0; k < 2; ++k) {
    result.roi_points[k] = rect_point(roi, normalized[33 + k].x(), normalized[33 + k].y()) + Eigen::Vector2d::Constant(kToAtu);
  }
  result.next_roi = BlazePose::roi_from_points(result.roi_points[0], result.roi_points[1]);
  if (mirrored) swap_left_right_labels(result);
  if (options.segmentation && !mirrored) {
    const torch::Tensor mask = torch::sigmoid(out[2][0].squeeze(-1)).contiguous();  // (256, 256)
    const auto m = mask.accessor<float, 2>();
    result.segmentation = Image(rgb.width, rgb.height, 1);
    for (int y = 0; y < rgb.height; ++y) {
      for (int x = 0; x < rgb.width; ++x) {
        const double dx = x - roi.cx, dy = y - roi.cy;
        const double u = (c * dx + s * dy) / roi.width + 0.5, v = (-s * dx + c * dy) / roi.height + 0.5;
        const double px = u * kLandmarkSize, py = v * kLandmarkSize;
        if (px < -0.5 || py < -0.5 || px > kLandmarkSize - 0.5 || py > kLandmarkSize - 0.5) continue;
        const int x0 = std::clamp(static_cast<int>(std::floor(px)), 0, kLandmarkSize - 1);
        const int y0 = std::clamp(static_cast<int>(std::floor(py)), 0, kLandmarkSize - 1);
        const int x1 = std::min(x0 + 1, kLandmarkSize - 1), y1 = std::min(y0 + 1, kLandmarkSize - 1);
        const double fx = std::clamp(px - x0, 0.0, 1.0), fy = std::clamp(py - y0, 0.0, 1.0);
        const double value = (m[y0][x0] * (1 - fx) + m[y0][x1] * fx) * (1 - fy) + (m[y1][x0] * (1 - fx) + m[y1][x1] * fx) * fy;
        result.segmentation.at(x, y)[0] = static_cast<uint8_t>(std::lround(255 * std::clamp(value, 0.0, 1.0)));
      }
    }
  }
  return result;
}

}  // namespace

PoseResult BlazePose::run_landmarks(const Image& rgb, const RotatedRect& roi_in_atu) const {
  const RotatedRect roi = shifted(roi_in_atu, -kToAtu);
  PoseResult result = landmark_pass(*landmarker_, options_, rgb, roi, false);
  if (options_.mirror_average) {
    average_mirrored_reading(result, landmark_pass(*landmarker_, options_, rgb, roi, true), options_.min_tracking);
  }
  result.roi = roi_in_atu;
  return result;
}

PoseResult BlazePose::detect(const Image& rgb) {
  PoseResult result;
  const std::vector<Detection> detections = run_detector(rgb);
  if (detections.empty()) {
    previous_roi_.reset();
    return result;
  }
  const Detection& best = detections.front();
  result = run_landmarks(rgb, roi_from_points(best.keypoints[0], best.keypoints[1]));
  result.detection = best;
  return result;
}

PoseResult BlazePose::track(const Image& rgb) {
  PoseResult result;
  if (previous_roi_) {
    result = run_landmarks(rgb, *previous_roi_);
    if (!result.found) result = detect(rgb);
  } else {
    result = detect(rgb);
  }
  if (result.found) {
    previous_roi_ = result.next_roi;
  } else {
    previous_roi_.reset();
  }
  return result;
}

}  // namespace atu::vision
