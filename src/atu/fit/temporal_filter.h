// Gaussian smoothing of sequences along time, for the tracker's output filter and the
// benchmark's smoothed per-frame baseline. A Gaussian (not a One-Euro or Savitzky-Golay
// filter) because both uses are offline over a whole sequence and want a symmetric kernel
// with no lag.
#pragma once

#include <torch/torch.h>

namespace atu::fit {

enum class SequenceEdges {
  kClamp,      // the first and last frames repeated: a sequence slows to a stop at its ends
  kOddReflect  // reflected through the first and last values (x_{-k} = 2 x_0 - x_k): linear
               // motion passes unchanged, and a sequence that starts at zero stays at zero there
};

// x (T,...) any floating dtype, smoothed along dim 0 by a normalised Gaussian of standard
// deviation sigma_frames (its radius ceil(3 sigma), at most T - 1); x itself when
// sigma_frames <= 0 or T < 2.
torch::Tensor gaussian_smooth_in_time(const torch::Tensor& x, double sigma_frames, SequenceEdges edges);

}  // namespace atu::fit
