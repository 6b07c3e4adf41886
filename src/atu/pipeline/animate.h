// `atu animate`: the whole method over one work directory, as resumable stages
//   prepare       the mesh normalised; first_frame.png (I_0), prompt.txt (the paper's full
//                 prompt), camera.json (the view every later stage uses), mesh_info.json
//   registration  registration/ (atu register's files): the body fit at t = 0 and the binding
//   video         video/video.mp4 from the backend (video, command or mocap), generation.json
//                 (provenance, frame-0 difference); mocap also writes video/gt.npz
//   tracking      tracking/ (atu track's files) with checkpoints: an interrupted run resumes
//   export        animation.glb, animation_skinned.glb, motion.npz, motion.bvh, preview.mp4,
//                 [frames/], export.json; evaluation.json when the video has ground truth
// Registration runs before the video: the mocap backend animates the input mesh through
// its binding, and the other backends do not depend on it.
//
// manifest.json records each finished stage with the digest of its inputs; a re-run skips
// stages whose inputs are unchanged, `from` re-runs from a stage on. summary.json lists
// every output.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "atu/eval/tracking_metrics.h"
#include "atu/pipeline/export_stage.h"
#include "atu/pipeline/registration_stage.h"
#include "atu/pipeline/tracking_stage.h"

namespace atu::pipeline {

struct AnimateOptions {
  std::filesystem::path mesh;
  geometry::UpAxis up = geometry::UpAxis::kAuto;
  std::string prompt;  // the action ("dancing K-pop")
  std::filesystem::path output;
  std::string model = "default";   // body model spec
  std::filesystem::path prior;     // pose prior .npz (optional)
  std::filesystem::path camera;    // a view file (atu render --camera-out); default: the conditioning view
  int width = 768, height = 1280;  // I_0 and the generated video (the paper's VDM size)

  std::string backend = "mocap";   // video | command | mocap
  std::filesystem::path video;     // backend video: the user's video or frame folder
  std::string command;             // backend command: the template (generate/command_generator.h)
  double command_timeout_s = 3600;
  std::string motion;              // backend mocap: a built-in clip name or a .bvh; empty: from the prompt
  double duration_s = 5.0, fps = 30.0;
  uint64_t seed = 0;
  int max_frames = 0;              // > 0: only the first frames of the video are tracked

  RegistrationStageOptions registration;
  TrackingStageOptions tracking;
  ExportOptions exports;
  std::string from;                // re-run from this stage (and every later one)
};

// The stage names in order.
const std::vector<std::string>& animate_stages();

struct StageRun {
  std::string name;
  std::string status;  // "ran", "skipped" (unchanged), "resumed" (tracking from a checkpoint)
  double seconds = 0;
};

struct AnimateResult {
  std::vector<StageRun> stages;
  nlohmann::json summary;                   // also <dir>/summary.json
  std::optional<eval::MotionErrors> errors;  // against the mocap backend's ground truth
};

// Throws atu::Error naming the stage for bad input (output path is a file, unknown backend,
// missing video, a command that fails); the stages finished before keep their outputs.
AnimateResult animate(const AnimateOptions& options);

// The tracking of <dir> against the ground truth a mocap video came with (metres).
eval::MotionErrors evaluate_against_ground_truth(const body::BodyModel& model, const TrackedMotion& motion,
                                                 const std::filesystem::path& gt_path);

}  // namespace atu::pipeline
