// The tracking benchmark (the paper's Table "metrics_pose" and its ablations, on atu's own
// data): reference-generator videos (untextured renders on white) of open body models with
// varied shapes performing CMU clips, 5 s at 30 fps; each video is tracked from the rest
// mesh (registered from its own renders, as any input is) and compared with gt.
//
// Methods: "atu" (trajectory MLPs, every term), "per_frame" (SMPLify-style: the same data
// terms on per-frame parameters, no temporal term), "per_frame_smoothed" (its output joints
// and vertices through a Gaussian filter, sigma 2 frames), and the ablations
// "no_temporal" (neither temporal term), "no_acceleration", "no_bending", "no_pose_prior",
// "no_shading", "no_world" (without the 3D landmarks: their points and their angles),
// "no_world_angles" (without the torso-angle terms on them), "no_filter" (without the output
// smoothing), "no_twist" (without the torso-twist limit), "no_warmup" (without the landmark
// warm-up), "no_leg_depth" (the legs' frame-0 depth difference of the 3D landmarks fading
// like the other points', fit/world_landmark_targets.h), "no_limb_bias" (frame 0's landmark
// bias fixed in the image for the limbs' points too, fit/landmark_calibration.h),
// "no_still_feet" (without the still-feet term), "opt_parameters" (per-frame parameters with
// the temporal terms and the filter). The per-frame baselines and "no_temporal" go without the
// still-feet term too: it is a difference between frames.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "atu/body/pose_prior.h"
#include "atu/eval/tracking_metrics.h"
#include "atu/fit/tracker.h"
#include "atu/fit/tracking_observations.h"
#include "atu/generate/mocap_reference.h"
#include "atu/vision/blazepose.h"

namespace atu::eval {

struct TrackingSequence {
  std::string name;
  std::string model = "default";  // body model spec; "makehuman" reads <shared>/makehuman
  std::string clip;               // "debian:01_01.bvh" (assimp-testmodels) or "shared:mocap/131_01.bvh"
  double start_s = 0;
  double duration_s = 5;
  double fps = 30;
  uint64_t shape_seed = 0;        // betas ~ N(0,1) clamped to +-2 sigma, from this seed (0: mean shape)
};

// The versioned definition (in tracking_benchmark.cpp), as JSON.
std::string default_tracking_sequences_json();
std::vector<TrackingSequence> parse_tracking_sequences(const std::string& json_text, const std::string& source);
// A --sequences file, or the built-in definition when `file` is empty.
std::vector<TrackingSequence> load_tracking_sequences(const std::filesystem::path& file);
// The stretch of its clip each sequence shows, for priors that must not train on it.
std::vector<body::ClipWindow> sequence_windows(const std::vector<TrackingSequence>& sequences);
// Whether a prior given for `model` serves any of the sequences ("" serves every model).
bool prior_serves(const std::vector<TrackingSequence>& sequences, const std::string& model);

struct TrackingBenchmarkOptions {
  std::vector<std::string> methods = {"atu", "per_frame", "per_frame_smoothed"};
  int width = 384, height = 640;  // video and working size
  int max_frames = -1;            // testing: cut every sequence
  fit::TrackerOptions tracker;    // for "atu"; the others change it as their names say
  // Full-fit iterations of the methods whose trajectory is per-frame parameters (per_frame,
  // per_frame_smoothed, opt_parameters); 0: the tracker's. A frame's own parameters move only in the steps whose
  // batch holds it (iterations * batch / frames of them: 128 of 2400 on a 150-frame clip), while
  // the MLPs' shared weights move every frame at every step, so at the tracker's count those fits
  // stop far from converged. SMPLify-X, the paper's baseline, fits each frame to convergence. On
  // the walk the smoothed baseline's MPJPE fell from 0.0574 m at 2400 to 0.0471 at 6400, where
  // its fit stopped as converged; the jump's fell from 0.0601 to 0.0473 at 6400 and 0.0414 at
  // 12800, where it stopped as converged after 12475 of its 14675 (README, Accuracy on the
  // benchmark). The convergence rule ends a fit from its schedule's second half on.
  int per_frame_iterations = 12800;
  fit::ObservationOptions observations;  // landmarks and silhouettes of the videos
  std::string landmark_model = "full";  // BlazePose on the videos (as atu animate); registration uses the one passed
  bool landmark_mirror = false;         // BlazePose's mirrored second reading averaged in (BlazePoseOptions::mirror_average)
  // Pose priors by the sequences' model name ("default", "makehuman"); the key "" serves
  // every model without a prior of its own. A prior must know its model's joints.
  std::map<std::string, const body::PosePrior*> priors;
  const body::PosePrior* prior_for(const std::string& model) const;  // nullptr: none
  std::filesystem::path shared_dir;  // ../shared/data (for "shared:" clips and makehuman)
  std::filesystem::path debian_models_dir = "/usr/share/assimp/models";  // assimp-testmodels ("debian:" clips)
  // When set, each sequence's tracked and ground-truth joints and vertices (metres, the
  // normalised frame), the camera rotation and the landmarks go to DIR/<sequence>_<method>.npz.
  std::filesystem::path tracks_dir;
};

struct MethodSequenceResult {
  MotionErrors errors;
  MotionErrors initial;  // every frame at the registration (before tracking)
  double seconds = 0;    // tracking only
  std::string timings;   // where the time went
  // The divergence guard's view (fit/landmark_fit.h): the output's median landmark distance,
  // image heights (the median frame), its poorly fit frames, the warm-ups and whole fits started
  // again.
  double landmark_fit = 0;
  int frames_poorly_fit = 0;
  int restarts = 0;
  int refits = 0;
  int iterations = 0;      // done by the fit returned, its warm-up's included
  int refine_iterations = 0;  // of those, the per-frame refinement's (fit/tracker.h)
  int refine_iterations_rejected = 0;  // a refinement's the guard did not keep (not in `iterations`)
  bool converged = false;  // it stopped before its last iteration (fit/tracker.h)
};

struct TrackingBenchmarkResult {
  std::vector<TrackingSequence> sequences;
  std::vector<std::string> methods;
  std::vector<std::vector<MethodSequenceResult>> results;  // [method][sequence]
  std::vector<double> registration_seconds, observation_seconds;
  std::vector<int> frames_without_person;
  std::vector<int> frames_mirrored;  // frames BlazePose read mirrored, relabelled
  std::vector<int> prior_frames_seen;  // frames of the sequence its prior trained on (-1: unknown)
  MotionErrors mean(size_t method) const;
  double mean_seconds(size_t method) const;
  std::string table() const;      // method x MPJPE / PA-MPJPE / PVE / Accel / seconds
  nlohmann::json to_json() const;  // {"methods": {...}, "units": {...}, "sequences": [...]}
};

// A sequence's video and its truth, as the benchmark makes them.
struct TrackingVideo {
  generate::MocapReference reference;  // the retargeted motion, its camera and normalisation
  std::vector<Image> frames;           // the reference renders (untextured, white background)
  // In the normalised frame: (T,V,3), (T,24,3) SMPL joints, (T,33,3) BlazePose points, float32.
  torch::Tensor gt_vertices, gt_joints, gt_landmarks;
};
TrackingVideo make_tracking_video(const body::BodyModel& model, const TrackingSequence& seq, const TrackingBenchmarkOptions& options);

TrackingBenchmarkResult run_tracking_benchmark(const std::vector<TrackingSequence>& sequences, vision::BlazePose& pose,
                                               const TrackingBenchmarkOptions& options);

// Options of a named method derived from the full method's; per_frame_iterations as
// TrackingBenchmarkOptions has it.
fit::TrackerOptions method_options(const std::string& method, const fit::TrackerOptions& atu, int per_frame_iterations = 0);

}  // namespace atu::eval
