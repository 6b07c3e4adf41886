// A motion of a body model: per-frame local joint rotations, root rotation and translation,
// as `atu motion retarget` writes it, the reference generator plays it and the tracker
// exports it. Stored as .npz (float32, C order):
//   pose (F,J,3) axis-angle local to each parent (pose[:,0] = 0: the root is in R)
//   global_rotation (F,3,3), translation (F,3), betas (S), fps (), smpl_joints (F,24,3)
//   joint_names, model, source (text)
// world = global_rotation * model(betas, pose) + translation, metres, +Y up.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "atu/body/body_model.h"
#include "atu/io/npy.h"

namespace atu::body {

struct BodyMotion {
  std::string model;   // body model name
  std::string source;  // where the motion came from (a BVH, a video)
  double fps = 30.0;
  std::vector<std::string> joint_names;  // (J) of the model
  torch::Tensor betas;            // (S) float32
  torch::Tensor pose;             // (F,J,3) float32
  torch::Tensor global_rotation;  // (F,3,3) float32
  torch::Tensor translation;      // (F,3) float32

  int num_frames() const { return pose.defined() ? static_cast<int>(pose.size(0)) : 0; }
  // Frames [begin, end).
  BodyMotion slice(int begin, int end) const;
};

// Posed vertices and joints of frames [begin, end) (all when end < 0), batched.
BodyOutput pose_motion(const BodyModel& model, const BodyMotion& motion, int begin = 0, int end = -1);

// The layout above as arrays, smpl_joints computed with `model` (for callers adding keys).
io::NpzArchive motion_npz(const BodyMotion& motion, const BodyModel& model);
// Writes motion_npz. Atomic, deterministic.
void save_motion_npz(const std::filesystem::path& path, const BodyMotion& motion, const BodyModel& model);
// Throws atu::Error naming the file and key for missing keys, bad shapes, non-finite values.
BodyMotion load_motion_npz(const std::filesystem::path& path);

// Makes axis-angle tracks continuous in time: each frame's (J,3) rotations take the
// equivalent axis-angle (angle + 2 pi k, or the opposite axis) nearest the previous frame.
// pose (F,J,3) float32, modified in place.
void make_axis_angle_continuous(torch::Tensor& pose);

}  // namespace atu::body
