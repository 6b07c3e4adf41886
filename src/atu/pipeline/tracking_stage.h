// The tracking stage of a work directory: observations of the video (landmarks, silhouettes),
// the tracker, and its files (what `atu track` and `atu animate` write):
//   tracking.npz    pose (T,J,3), global_rotation (T,3,3), translation (T,3), betas (S),
//                   scale (), body_joints (T,24,3) and mesh_vertices (T,V,3) normalised frame,
//                   fps (), model, joint_names (text)
//   tracking.json   iterations, loss log, timings, frames without a person, first-frame check,
//                   the landmark fit per frame (the divergence guard's measure), its restarts
//   view.json       the camera (working size) and the mesh's normalisation
//   frames/frame_NNNN.ply  the deformed input mesh per frame, in the input file's frame
//   checkpoint.pt   the tracker's checkpoint (resume with --resume)
#pragma once

#include <filesystem>
#include <optional>

#include <nlohmann/json.hpp>

#include "atu/body/body_model.h"
#include "atu/body/pose_prior.h"
#include "atu/core/image.h"
#include "atu/fit/tracker.h"
#include "atu/fit/tracking_observations.h"
#include "atu/pipeline/input_mesh.h"
#include "atu/pipeline/registration_stage.h"
#include "atu/pipeline/view.h"
#include "atu/vision/blazepose.h"

namespace atu::pipeline {

struct TrackingStageOptions {
  fit::TrackerOptions tracker;
  fit::ObservationOptions observations;
  // BlazePose on the video; use heavy with the 3D term (its metric landmarks are better: atu
  // bench tracking, seed 0, MPJPE 0.112 m against full's 0.122 m with the term on).
  std::string landmark_model = "full";
  // BlazePose's mirrored second reading of each frame averaged in (BlazePoseOptions::mirror_average),
  // at twice its time. Off: its landmarks are nearer the truth, yet the benchmark's tracks got worse
  // (seed 0, MPJPE 0.0586 m against 0.0562; docs/tracking-history.md).
  bool landmark_mirror = false;
  int width = 384, height = 640;      // working size (the paper's)
  std::optional<render::Camera> camera;  // a user's camera (scaled to the working size); default: the conditioning view
  double min_first_frame_iou = 0.7;   // below: warn that the video may not show this mesh
};

struct TrackedVideo {
  fit::TrackingResult result;
  fit::ObservationReport observations;
  render::Camera camera;       // working size, normalised frame
  double first_frame_iou = 0;  // input mesh's mask vs frame 0's silhouette
  double fps = 30;
};

// frames: the video. Throws atu::Error for a binding of another mesh, a video with another
// aspect ratio than the camera, or zero frames; warns when frame 0 does not look like the mesh.
TrackedVideo track_video(const InputMesh& input, const body::BodyModel& model, const LoadedRegistration& registration,
                         const std::vector<Image>& frames, double fps, vision::BlazePose& pose,
                         const body::PosePrior* prior, const TrackingStageOptions& options);

// Writes the files above into dir; frames/ only when write_frames.
void write_tracking(const std::filesystem::path& dir, const InputMesh& input, const body::BodyModel& model,
                    const TrackedVideo& tracked, bool write_frames);

// The conditioning camera of a normalised mesh at a size (what atu render and the generator use).
render::Camera conditioning_camera(const MatX3f& normalized_vertices, int width, int height);

}  // namespace atu::pipeline
