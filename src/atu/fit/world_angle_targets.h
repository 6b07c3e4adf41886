// Two angles of the torso that BlazePose's metric 3D landmarks show, per frame, as targets for
// the tracker's torso-angle terms: the twist (body::blazepose_torso_twist, the shoulder line
// against the hip line about the spine) and the hip line's heading (hip_heading: its angle
// about the camera's vertical axis).
//
// Why angles and not only the 3D points: the hips lie within 10 cm of the hip-centred targets'
// origin, so a pelvis turned 40 degrees moves them by less than the 3D term's dead zone and
// its pull is nothing; an angle has no lever arm. On the development set's 2-s jump the
// track's twist was 35 degrees off the truth on average and its hip line's heading 40, the
// landmarks' 7 and 10 (a numpy check of the `--save-tracks` files).
//
// Why a median along time: BlazePose's angles jump by 50-120 degrees for single frames (the
// boxer's punches); over 9 frames the median takes the twist's mean error on the development
// set's boxing from 14 to 4 degrees (2-7 on its four sequences) while a turn lasting 0.3 s passes.
#pragma once

#include <torch/torch.h>

namespace atu::fit {

struct WorldAngleTargets {
  torch::Tensor angle;       // (T) float32 radians, continuous along time (no 2 pi jumps)
  torch::Tensor confidence;  // (T) float32: the median's frames' least confidence; 0: no target
};

// angle (T) radians of each frame, confidence (T) (0: not seen; a frame whose angle is not
// finite counts as unseen); window (odd, >= 1): frames the median takes, centred on each
// frame, of those seen. A frame whose window holds no seen frame gets confidence 0.
WorldAngleTargets median_angle_targets(const torch::Tensor& angle, const torch::Tensor& confidence, int window);

// The hip line's heading (B) radians: atan2(z, x) of BlazePose's right-to-left hip (points 24
// -> 23) in camera axes (x right, z away from the camera), points (B,33,3). Differentiable
// while the hip line is not parallel to the camera's vertical axis.
torch::Tensor hip_heading(const torch::Tensor& points);

// The twist and the hip heading of observed (T,33,3), BlazePose's metric landmarks in camera
// axes, with confidence (T,33) float32 (0: not seen): each a median over `window` frames
// (median_angle_targets), its confidence the least of the points it reads (shoulders 11, 12
// and hips 23, 24; the hips alone), the heading's also scaled by the observed hip line's
// squared horizontal fraction (a hip line seen along the vertical has no heading).
WorldAngleTargets make_world_twist_targets(const torch::Tensor& observed, const torch::Tensor& confidence, int window);
WorldAngleTargets make_world_hip_heading_targets(const torch::Tensor& observed, const torch::Tensor& confidence, int window);

}  // namespace atu::fit
