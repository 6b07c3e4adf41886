// Which of BlazePose's foot points (heels 29, 30; toes 31, 32) stand still from one frame to the
// next, read from a video's landmarks: the weights of the tracker's still-feet term (not in the
// paper), which holds such a point still in 3D.
//
// Why: one view leaves a foot's depth open, and the depth the tracker takes from BlazePose's
// metric landmarks moves from frame to frame with BlazePose's pose-dependent error, so a planted
// foot slides back and forth along its camera ray. A foot planted on the floor does not move;
// with a camera that does not move, its image does not either, and that is what can be read:
// a point whose image is still and which is at the feet's lowest is taken to be planted. A
// point that moves only along its camera ray would be read as still too; the height test
// leaves out a foot swinging through the air, and a foot held still in the air is still.
//
// Written by hand: no packaged library reads foot contact from 2D and 3D landmarks.
#pragma once

#include <array>

#include <torch/torch.h>

namespace atu::fit {

// The foot points, in the order of foot_contact_weights' columns.
constexpr std::array<int64_t, 4> kFootPoints = {29, 30, 31, 32};  // left heel, right heel, left toe, right toe
// kFootPoints as an index tensor (4) int64, for index_select.
torch::Tensor foot_point_indices();

struct FootContactOptions {
  // Image speed at which a point's weight is exp(-1), in image heights per 1/30 s (so the
  // same physical speed at any frame rate): 0.004 is 2.6 px per frame at 640 px.
  double still_speed = 0.004;
  // Height above the lowest of the four foot points (BlazePose's metric landmarks, metres) at
  // which the weight is exp(-1): a foot swinging through the air is not planted.
  double height_zone = 0.08;
};

// landmarks (T,33,3) float32: x, y pixels and confidence (0: not seen); image_height pixels;
// fps > 0; world (T,33,3) float32 BlazePose's metric landmarks in camera axes (+y down), or
// undefined (no height test). Returns (T-1,4) float32 in [0,1]: row t the weight that foot
// point kFootPoints[k] stands still from frame t to frame t+1 (the two frames' least
// confidence times the stillness of its image speed times, with `world`, its nearness to the
// lowest foot point in both frames). Zero rows for T < 2.
torch::Tensor foot_contact_weights(const torch::Tensor& landmarks, double image_height, double fps, const torch::Tensor& world,
                                   const FootContactOptions& options = {});

}  // namespace atu::fit
