// Test-time augmentation for BlazePose: the landmark model reads its crop a second time
// mirrored (labels exchanged back, metric x negated), and the two readings are averaged.
// The two err partly independently: on the tracking benchmark's six videos the mean lies
// 6% nearer the truth in the image and 3.5% nearer in 3D than the plain reading (README,
// Tracking). The mirrored reading alone is the worse of the two, and sometimes it is unsure
// which way a half of the body faces and draws its two sides together (the benchmark's rest
// pose: the hips 9 px apart instead of 43, their labels crossed); such a half is left as
// read. Hand-written: no packaged library averages BlazePose readings.
#pragma once

#include <array>

#include "atu/vision/blazepose.h"
#include "atu/vision/left_right_swaps.h"

namespace atu::vision {

// Whether `other`'s torso line of the half (left minus right in the image: the shoulders
// for the upper half, the hips for the lower) runs `plain`'s way at half its length or more.
bool halves_agree(const PoseResult& plain, const PoseResult& other, BodyHalf half);

// Averages `mirrored` (already relabelled) into `plain`, half by half where they agree:
// image landmarks, depth, visibility, presence and metric landmarks; the pose flag and the
// next frame's region (from the mean of the two readings' region points) when both halves
// agree. `mirrored`'s own pose flag does not gate it: a reading that found no person is
// seldom a body whose torso lines run the plain reading's way. Returns which halves were
// averaged ({upper, lower}).
std::array<bool, 2> average_mirrored_reading(PoseResult& plain, const PoseResult& mirrored, double min_tracking);

}  // namespace atu::vision
