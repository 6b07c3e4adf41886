// Removing frame 0's difference between the video's BlazePose landmarks and the body's
// landmark map from every frame (the tracker's landmark calibration; not in the paper).
//
// Frame 0 is the conditioning render of the registered mesh, so any difference there is
// BlazePose's own bias against atu's landmark map (its hips sit ~2% of the image height from
// the map's, its wrists 2-11 px off along or across the forearm on the benchmark's frame 0),
// and left in, that bias pulls every frame's body.
// A bias held fixed in the image is right only while the limb keeps its frame-0 direction: a
// wrist offset up the forearm of a hanging arm points down the forearm of an arm raised into
// a guard, so a fixed offset puts the raised wrist twice the offset too low. With
// follow_limbs, the bias of a limb's landmark (elbows, wrists, hand points, knees, ankles,
// heels, toes) is held in the frame of its limb in the image instead: the part along the
// limb scales with the limb's length in the image (a 3D offset along the limb foreshortens
// with it), the part across it turns with it. The torso's and the face's points keep the fixed
// bias. Written by hand: no packaged library calibrates BlazePose against a body model.
#pragma once

#include <torch/torch.h>

namespace atu::fit {

// observed (T,33,3) float32: x, y pixels and confidence (0: not seen); model_px (33,2) float32
// the body's landmark map at frame 0 projected into the frames; use (33) float32 in {0,1}: the
// landmarks whose frame-0 bias is removed (seen at frame 0 and mapped on the body). Returns
// (T,33,3): observed with each used landmark's bias removed (confidences unchanged). A limb
// whose two landmarks are not both seen in a frame, or lie closer than 2 px there (or at frame
// 0), takes the fixed bias in that frame.
torch::Tensor calibrated_landmarks(const torch::Tensor& observed, const torch::Tensor& model_px, const torch::Tensor& use,
                                   bool follow_limbs);

}  // namespace atu::fit
