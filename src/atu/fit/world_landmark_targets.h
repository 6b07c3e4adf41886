// BlazePose's metric 3D landmarks turned into the tracker's 3D targets: brought from metres to
// the body's normalised units by one scale fitted on frame 0 (where the registered body is the
// truth), with frame 0's difference from the body removed while the pose holds.
//
// Why "while the pose holds": BlazePose's depth error depends on the pose. On the benchmark's
// rest pose it puts the shoulders and head about 0.2 m and the wrists 0.3 m towards the camera;
// a frame later in the clip has other errors, centred near zero. Removing frame 0's error from
// every frame (or from each landmark while that landmark stays near its frame-0 place, which
// the torso always does) leant every default-body track back by 0.05-0.10 m at the head. So the
// correction fades with how far the whole pose has moved from frame 0's: all of it for a still
// video, none once the pose is another (README, Tracking).
//
// The legs' depth is the exception: BlazePose puts the toes 0.15-0.21 m behind the truth
// relative to the hips at frame 0, and 0.08-0.17 m on average over the other frames of the
// benchmark's four sequences that keep facing the camera (about none on the two that turn by
// 100 and 190 degrees, as a bias turning with the body would): a bias that lasts, unlike the
// rest pose's errors of the arms and head (tools/track_depth_errors.py on the benchmark's
// `--save-tracks` files). The ankles' is 0.08-0.11 m at frame 0. So with keep_leg_depth the
// depth part of frame 0's difference of the legs' points (knees, ankles, heels and toes) is
// removed from every frame, turned with the body: scaled by the cosine of the hip line's
// heading change since frame 0 (a median along time, world_angle_targets.h), so a body that
// has turned its back keeps the bias mirrored and one seen side-on none of it.
//
// Along the spine there is a lasting bias too, and spine_keep can remove part of it (off by
// default). On the default body BlazePose puts the shoulders, arms and nose 9-19 cm below the
// truth relative to the hips at frame 0 (camera y), and 4-13 cm on average over the later frames
// of its walk, jump, boxing and dance: about 0.6 of frame 0's, the rest being the rest pose's own
// error (MakeHuman's body: -1 to 8 cm at frame 0, -3 to 4 cm later). With spine_keep > 0 that
// fraction of each point's frame-0 difference along the spine (hips' midpoint to shoulders'
// midpoint, the body's at frame 0) is removed from every frame the pose no longer holds, along
// that frame's observed spine, so it turns with a body that bends or lies down. At 0.5 it about
// halves the default body's vertical error of those points in the targets, but on the benchmark
// at seed 1 the walk's MPJPE fell by 2.0 mm and the default dance's rose by 5.7 mm, in depth
// (docs/tracking-history.md).
#pragma once

#include <torch/torch.h>

namespace atu::fit {

struct WorldLandmarkTargets {
  torch::Tensor points;      // (T,33,3) float32, body units, camera axes, hip-centred; undefined when refused
  torch::Tensor confidence;  // (T,33) float32; 0 for the face points and unseen ones
  double scale = 0;          // metres to body units
  double frame0_difference = 0;  // confidence-weighted mean |observation - body| at frame 0, body units
};

// observed (T,33,3) float32: BlazePose's metric landmarks (metres, camera axes, hip-centred);
// confidence (T,33) float32 (0: not seen); model0 (33,3) float32: the body's landmarks at
// frame 0 in camera axes, body units; pose_hold_scale: body units of mean landmark movement at
// which frame 0's correction has fallen to 1/e. Face points are left out (eleven points on the
// head would outweigh the neck's one joint). Refused (points undefined) when frame 0 has fewer
// than 4 seen body points or no positive scale. keep_leg_depth: the legs' depth correction
// above, its heading a median over heading_window frames (odd); a frame whose heading (or
// frame 0's) has no confidence fades like the other points. spine_keep: the fraction of the
// spine's part above (0: none, every point's whole difference fades); a frame whose shoulders or
// hips are unseen takes frame 0's spine.
WorldLandmarkTargets make_world_landmark_targets(const torch::Tensor& observed, const torch::Tensor& confidence,
                                                 const torch::Tensor& model0, double pose_hold_scale,
                                                 bool keep_leg_depth = false, int heading_window = 9,
                                                 double spine_keep = 0);

}  // namespace atu::fit
