// The export stage of a work directory: the tracked motion as files animation tools import.
//   animation.glb          the input mesh with one morph target per frame and a weights
//                          channel (frame k plays exactly the tracked mesh k), file's units/axes
//   animation_skinned.glb  the input mesh skinned to the body model's skeleton (weights carried
//                          over through the binding), one rotation channel per joint: editable,
//                          within skinning error of the tracked meshes
//   motion.npz             per-frame body parameters in the body model's metres (body_motion.h
//                          layout); for SMPL-layout skeletons also AMASS's keys: poses (T,72),
//                          trans (T,3), betas, mocap_framerate, gender
//   motion.bvh             the body skeleton's motion
//   preview.mp4            the video beside front and side renders of the animated mesh
//   frames/frame_NNNN.ply  (with --frames) the tracked mesh per frame, file's frame
#pragma once

#include <filesystem>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "atu/body/body_model.h"
#include "atu/body/body_motion.h"
#include "atu/fit/binding.h"
#include "atu/pipeline/input_mesh.h"
#include "atu/pipeline/tracking_stage.h"
#include "atu/render/camera.h"

namespace atu::pipeline {

// What the exporters need from tracking (from a TrackedVideo, or read back from its folder).
struct TrackedMotion {
  torch::Tensor pose;             // (T,J,3) float32 axis-angle, local to each parent
  torch::Tensor global_rotation;  // (T,3,3) float32
  torch::Tensor translation;      // (T,3) float32, normalised frame
  torch::Tensor betas;            // (S) float32
  double scale = 1;               // normalised = scale * R * model + T
  double fps = 30;
  torch::Tensor mesh_vertices;    // (T,V,3) float32, the deformed input, normalised frame
  render::Camera camera;          // the tracking camera (working size)
  int frames() const { return static_cast<int>(pose.size(0)); }
};

TrackedMotion tracked_motion(const TrackedVideo& tracked);
// From write_tracking's files (tracking.npz, view.json). Throws atu::Error naming the file.
TrackedMotion load_tracked_motion(const std::filesystem::path& tracking_dir);

// The motion in the body model's metres: world = R_t * model(beta, theta_t) + T_t / scale.
body::BodyMotion body_motion_of(const TrackedMotion& motion, const body::BodyModel& model, const std::string& source);

struct ExportOptions {
  bool skinned = true;   // animation_skinned.glb
  bool preview = true;   // preview.mp4
  bool frames = false;   // frames/*.ply
};

// Writes the files above into dir (each atomically); video: the tracked video (for the
// preview). Returns the report (files, sizes, the morph file's playback error, the skinned
// file's skinning error in body heights). Throws atu::Error (kIo) when a file cannot be written.
nlohmann::json export_animation(const std::filesystem::path& dir, const InputMesh& input, const body::BodyModel& model,
                                const fit::Binding& binding, const TrackedMotion& motion,
                                const std::filesystem::path& video, const ExportOptions& options = {});

}  // namespace atu::pipeline
