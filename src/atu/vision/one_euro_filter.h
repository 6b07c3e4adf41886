// One-Euro filter (Casiez, Roussel, Vogel 2012), the filter MediaPipe smooths pose landmarks
// with: a low-pass whose cutoff rises with speed, so slow jitter is removed and fast motion
// is followed. The paper's "apply a smoothing filter" on landmarks.
#pragma once

#include <cmath>
#include <optional>

namespace atu::vision {

struct OneEuroParameters {
  // MediaPipe's pose landmark filtering (pose_landmark_filtering.pbtxt): min cutoff 0.05 Hz,
  // beta 80, derivative cutoff 1 Hz, on coordinates divided by the body's scale.
  double min_cutoff = 0.05;
  double beta = 80.0;
  double derivative_cutoff = 1.0;
};

class OneEuroFilter {
 public:
  explicit OneEuroFilter(const OneEuroParameters& p = {}) : p_(p) {}

  // value at time t (seconds); returns the filtered value. The first call passes through.
  double filter(double value, double t);
  void reset() { last_t_.reset(); }

 private:
  static double alpha(double cutoff, double dt) {
    const double tau = 1.0 / (2 * M_PI * cutoff);
    return 1.0 / (1.0 + tau / dt);
  }
  OneEuroParameters p_;
  std::optional<double> last_t_;
  double x_ = 0, dx_ = 0;
};

inline double OneEuroFilter::filter(double value, double t) {
  if (!last_t_ || t <= *last_t_) {
    last_t_ = t;
    x_ = value;
    dx_ = 0;
    return value;
  }
  const double dt = t - *last_t_;
  last_t_ = t;
  const double derivative = (value - x_) / dt;
  dx_ += alpha(p_.derivative_cutoff, dt) * (derivative - dx_);
  const double cutoff = p_.min_cutoff + p_.beta * std::abs(dx_);
  x_ += alpha(cutoff, dt) * (value - x_);
  return x_;
}

}  // namespace atu::vision
