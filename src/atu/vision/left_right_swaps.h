// BlazePose on a video sometimes reads the person mirrored for a few frames: left and right
// labels exchanged and the body seen from behind instead of the front (its 3D heading jumps
// by ~160°), the whole body or one half of it (the shoulders alone, or the hips). On the
// benchmark's MakeHuman walk it did so in 13 frames just before the walker turned away, and
// the tracker followed it. A body cannot turn that far in 1/30 s, so each half's frames are
// relabelled where a two-state path (as read / mirrored) through the video, scored by the
// frame-to-frame change of that half's torso line's heading (shoulders for the upper half,
// hips for the lower) and a cost per mirrored frame, says so (Viterbi; hand-written: no
// packaged library runs a two-state Viterbi over BlazePose results).
#pragma once

#include <array>
#include <vector>

#include "atu/vision/blazepose.h"

namespace atu::vision {

// BlazePose's left-right landmark pairs (eyes, ears, mouth, and the limbs).
inline constexpr int kLeftRightLandmarks[16][2] = {{1, 4},   {2, 5},   {3, 6},   {7, 8},   {9, 10},  {11, 12},
                                                    {13, 14}, {15, 16}, {17, 18}, {19, 20}, {21, 22}, {23, 24},
                                                    {25, 26}, {27, 28}, {29, 30}, {31, 32}};

// Exchanges the left and right labels (positions, visibility, presence).
void swap_left_right_labels(std::array<Landmark, 33>& landmarks);
// The same for a whole reading: its image landmarks and its metric ones.
void swap_left_right_labels(PoseResult& frame);

// The upper half: landmarks 0-22 (face, shoulders, arms, hands); the lower: 23-32 (hips, legs, feet).
enum class BodyHalf { kUpper, kLower };
inline constexpr int kFirstLowerLandmark = 23;

// The half's torso line (left, right): the shoulders for the upper half, the hips for the lower.
inline std::array<int, 2> torso_line(BodyHalf half) {
  return half == BodyHalf::kLower ? std::array<int, 2>{23, 24} : std::array<int, 2>{11, 12};
}

// The half's other reading: its labels exchanged, and its depth negated about the hips'
// midpoint (the metric landmarks' z and the image landmarks' relative z), which keeps every
// point's image position and turns the half's torso line's heading h into 180° - h.
void mirror_reading(PoseResult& frame, BodyHalf half);
void mirror_reading(PoseResult& frame);  // both halves

struct LeftRightSwapOptions {
  double heading_sigma_deg = 15;  // a frame-to-frame heading change of this costs 1
  // Cost of each frame read mirrored: how much the path trusts BlazePose. A mirrored run
  // bounded by two ~160° jumps (each costing ~110) is relabelled up to ~100 frames long.
  double mirrored_frame_cost = 2;
  double min_visibility = 0.5;  // a line whose ends are less visible carries no heading
};

struct LeftRightSwapReport {
  std::vector<int> upper, lower;  // frames whose upper / lower half was relabelled
  std::vector<int> mirrored;      // frames with either half relabelled
  int runs = 0;                   // runs of consecutive frames in `mirrored`
};

// frames: BlazePose's results of consecutive video frames (frames without a person break
// the chain). Relabels in place the halves of frames the best paths read mirrored.
LeftRightSwapReport repair_left_right_swaps(std::vector<PoseResult>& frames, const LeftRightSwapOptions& options = {});

}  // namespace atu::vision
