// `atu track`: video tracking and motion transfer onto a registered mesh; `atu bench
// tracking`: the paper's tracking benchmark on reference-generator videos.
#include <cstdio>
#include <cstdlib>

#include "atu/body/model_spec.h"
#include "atu/body/pose_prior.h"
#include "atu/cli/command.h"
#include "atu/core/error.h"
#include "atu/core/log.h"
#include "atu/core/machine.h"
#include "atu/core/parallel.h"
#include "atu/core/atomic_file.h"
#include "atu/eval/tracking_benchmark.h"
#include "atu/io/video_io.h"
#include "atu/pipeline/input_mesh.h"
#include "atu/pipeline/registration_stage.h"
#include "atu/pipeline/tracking_stage.h"

namespace atu::cli {
namespace {

namespace fs = std::filesystem;

}  // namespace

void add_tracker_options(CLI::App* sub, fit::TrackerOptions& t) {
  sub->add_option("--iterations", t.iterations, "Adam iterations (the paper: up to 4000)")->check(CLI::Range(1, 100000))->capture_default_str();
  sub->add_option("--warmup-epochs", t.warmup_epochs, "Visits per frame of a warm-up on the 2D and 3D landmark terms alone (nothing rendered) before the full fit (0: none)")->check(CLI::Range(0.0, 10000.0))->capture_default_str();
  sub->add_option("--batch", t.batch, "Consecutive frames per step")->check(CLI::Range(1, 256))->capture_default_str();
  sub->add_option("--lr", t.learning_rate, "Learning rate of the trajectory MLPs")->capture_default_str();
  sub->add_option("--per-frame-lr", t.per_frame_learning_rate, "Learning rate of per-frame parameters and offsets")->capture_default_str();
  sub->add_option("--lr-end", t.learning_rate_end, "Learning rates fall along a cosine to this fraction at the last iteration (1: constant)")->check(CLI::Range(0.0, 1.0))->capture_default_str();
  sub->add_option("--average-tail", t.average_tail, "Return the trajectory's parameters averaged over this last fraction of the full fit's iterations (0: the last iterate)")->check(CLI::Range(0.0, 1.0))->capture_default_str();
  sub->add_option("--refine-iterations", t.refine_iterations, "After the MLPs' fit, fit per-frame parameters from their trajectory for at most this many more iterations, every term kept (-1, the default: as many as --iterations; 0: none)")->check(CLI::Range(-1, 100000))->capture_default_str();
  sub->add_option("--refine-lr", t.refine_learning_rate, "Learning rate of the per-frame refinement (--per-frame-lr is the per-frame baselines')")->check(CLI::NonNegativeNumber)->capture_default_str();
  sub->add_option("--mlp-hidden", t.trajectory.hidden, "Hidden units of each trajectory MLP layer (the paper: 128)")->check(CLI::Range(8, 2048))->capture_default_str();
  sub->add_option("--mlp-layers", t.trajectory.layers, "Linear layers per trajectory MLP (the paper: 4)")->check(CLI::Range(2, 16))->capture_default_str();
  sub->add_option("--gm-sigma", t.gm_sigma, "Geman-McClure scale of the landmark term, image heights")->capture_default_str();
  sub->add_option("--joint-weight", t.joint_weight, "Weight of the landmark term")->capture_default_str();
  sub->add_option("--world-weight", t.world_weight, "Weight of the 3D term on BlazePose's metric landmarks (0: off, as in the paper)")->capture_default_str();
  sub->add_option("--world-sigma", t.world_sigma, "Geman-McClure scale of the 3D landmark term, body heights")->capture_default_str();
  sub->add_option("--world-dead-zone", t.world_dead_zone, "Distance, body heights, within which the 3D landmark term does not pull (0: none)")->check(CLI::Range(0.0, 1.0))->capture_default_str();
  sub->add_option("--world-leg-dead-zone", t.world_leg_dead_zone, "That distance for the legs' points (knees to toes) alone (default: --world-dead-zone's)")->check(CLI::Range(0.0, 1.0));
  sub->add_option("--world-arm-dead-zone", t.world_arm_dead_zone, "That distance for the arms' points (elbows to finger tips) alone (default: --world-dead-zone's)")->check(CLI::Range(0.0, 1.0));
  add_switch(sub, "limb-bias", t.landmark_bias_follows_limbs,
             "Hold frame 0's landmark bias of the limbs' points in their limb's image frame rather than fixed in the image");
  add_switch(sub, "world-leg-depth", t.world_leg_depth,
             "Remove frame 0's depth difference of the legs' 3D landmarks from every frame, turned with the hips' heading");
  sub->add_option("--world-spine-keep", t.world_spine_keep, "The fraction of frame 0's difference of the 3D landmarks along the spine kept on every frame (0: it fades with the pose)")->check(CLI::Range(0.0, 1.0))->capture_default_str();
  sub->add_option("--world-twist-weight", t.world_twist_weight, "Weight of the torso's twist against the 3D landmarks' (a median along time; 0: off)")->capture_default_str();
  sub->add_option("--world-heading-weight", t.world_heading_weight, "Weight of the hip line's heading about the camera's vertical against the 3D landmarks' (0: off)")->capture_default_str();
  sub->add_option("--world-angle-zone", t.world_angle_zone_deg, "Degrees within which those two terms do not pull")->check(CLI::Range(0.0, 180.0))->capture_default_str();
  sub->add_option("--world-angle-window", t.world_angle_window, "Frames of the median of the 3D landmarks' angles (odd)")->check(CLI::Range(1, 301))->capture_default_str();
  sub->add_option("--silhouette-weight", t.silhouette_weight, "Weight of the silhouette term")->capture_default_str();
  sub->add_option("--shading-weight", t.shading_weight, "Weight of the shading term: the mesh in the conditioning look against the frames' grey levels (0: off, as in the paper)")->capture_default_str();
  sub->add_option("--shading-leg-weight", t.shading_leg_weight, "How much more the shading residual counts on the legs (1: as everywhere)")->check(CLI::NonNegativeNumber)->capture_default_str();
  sub->add_option("--shading-occlusion-margin", t.shading.occlusion_margin, "Image heights each side of an occlusion edge inside the body (a limb in front of it) left out of the shading term, rounded down to whole pixels of its render (0.00625: 2 of the 320-pixel silhouettes; 0: none)")->check(CLI::Range(0.0, 0.2))->capture_default_str();
  sub->add_option("--shading-occlusion-step", t.shading.occlusion_step, "Depth, body heights, between neighbouring pixels that makes such an edge")->check(CLI::PositiveNumber)->capture_default_str();
  sub->add_option("--temporal-weight", t.temporal_weight, "Weight of the temporal term")->capture_default_str();
  sub->add_option("--acceleration-weight", t.acceleration_weight, "Weight of the second differences of 3D joints and translation, per (1/30 s)^2 (0: off, as in the paper)")->capture_default_str();
  sub->add_option("--output-smoothing", t.output_smoothing_s, "Standard deviation, seconds, of the Gaussian that smooths the tracked trajectory along time (0: off, as in the paper)")->check(CLI::Range(0.0, 10.0))->capture_default_str();
  sub->add_option("--bending-weight", t.bending_weight, "Weight of the extreme-bending term")->capture_default_str();
  sub->add_option("--pose-weight", t.pose_weight, "Weight of the pose prior term")->capture_default_str();
  sub->add_option("--limit-weight", t.limit_weight, "Weight of the joint-angle limits")->capture_default_str();
  sub->add_option("--twist-weight", t.twist_weight, "Weight of the limit on the torso's twist (hip line against shoulder line, beyond 60 degrees)")->capture_default_str();
  sub->add_option("--floor-weight", t.floor_weight, "Weight of the floor term: the feet's joints below the lowest of them at frame 0 (0: off, the default; MPJPE rises with it, README)")->capture_default_str();
  sub->add_option("--floor-tolerance", t.floor_tolerance, "Body heights the feet may sink below that floor unpenalised")->check(CLI::Range(0.0, 1.0))->capture_default_str();
  sub->add_option("--still-feet-weight", t.still_feet_weight, "Weight of the still-feet term: heels and toes the video shows planted (still in the image, at the feet's lowest) held still in 3D between frames (0: off)")->capture_default_str();
  sub->add_option("--still-speed", t.foot_contacts.still_speed, "Image heights per 1/30 s at which a foot point's planted weight is 1/e")->check(CLI::PositiveNumber)->capture_default_str();
  sub->add_option("--still-height", t.foot_contacts.height_zone, "Metres above the lowest foot point (BlazePose's 3D landmarks) at which that weight is 1/e")->check(CLI::PositiveNumber)->capture_default_str();
  sub->add_option("--arap-weight", t.arap_weight, "Weight of ARAP on the deformed mesh (with offsets)")->capture_default_str();
  add_switch(sub, "offsets", t.offsets, "Per-vertex offsets on the deformed mesh, regularised by ARAP");
  sub->add_option("--converge-window", t.converge_window, "Stop when a window's mean loss is within 0.1% of the last window's (0: never)")->capture_default_str();
  sub->add_option("--seed", t.seed, "Random seed")->capture_default_str();
  sub->add_option("--poor-fit", t.poor_fit_threshold, "A frame whose landmarks lie more than this many image heights from the "
                  "tracked body's (median) is reported as poorly fit")->check(CLI::Range(0.0, 1.0))->capture_default_str();
  sub->add_option("--diverged-fraction", t.diverged_fraction, "More frames than this share poorly fit at the end of the "
                  "warm-up and the fit has gone wrong: the warm-up starts again")->check(CLI::Range(0.0, 1.0))->capture_default_str();
  sub->add_option("--restarts", t.restarts, "At most this many fresh warm-ups (seed + 1000, + 2000, ...) when one goes "
                  "wrong (0: warn only)")->check(CLI::Range(0, 20))->capture_default_str();
  sub->add_option("--refit-fraction", t.refit_fraction, "More frames than this share poorly fit at the end of the full fit "
                  "and it has gone wrong: the whole fit starts again")->check(CLI::Range(0.0, 1.0))->capture_default_str();
  sub->add_option("--refits", t.refits, "At most this many fresh whole fits when one ends poorly fit (0: warn only)")
      ->check(CLI::Range(0, 10))->capture_default_str();
}

void add_observation_options(CLI::App* sub, fit::ObservationOptions& o) {
  sub->add_option("--silhouette-scale", o.silhouette_scale,
                  "Size of the silhouettes and of the shading term's render, as a fraction of the working size")
      ->check(CLI::Range(0.05, 1.0))
      ->capture_default_str();
  add_switch(sub, "mirror-repair", o.repair_mirrored,
             "Relabel the frames (or body halves) BlazePose reads mirrored, left for right, where its torso's heading "
             "jumps by ~160 degrees and back");
}

void add_track_commands(CLI::App& app, Commands& commands) {
  struct Options {
    std::string mesh, video, registration, output, model = "default", prior, up = "auto", camera;
    pipeline::TrackingStageOptions stage;
    bool frames = true;
    int max_frames = -1;
  };
  auto o = std::make_shared<Options>();
  CLI::App* sub = app.add_subcommand(
      "track", "Track a video of the mesh with the registered body model as a deformation proxy (landmarks, silhouettes, "
               "temporal and pose terms); writes per-frame parameters and per-frame meshes");
  sub->add_option("--mesh", o->mesh, "The input mesh (as registered)")->required();
  sub->add_option("--video", o->video, "The video (file or folder of frames); frame 0 should be the conditioning render")->required();
  sub->add_option("--registration", o->registration, "Output folder of atu register")->required();
  sub->add_option("--model", o->model, "Body model spec (the one registered)")->capture_default_str();
  sub->add_option("--prior", o->prior, "Pose prior .npz (atu prior train or VPoser v2); default: the one setup.sh installs for the default body; none: without");
  sub->add_option("--up", o->up, "Up axis of the mesh file")->capture_default_str();
  sub->add_option("--camera", o->camera, "View file (atu render --camera-out) the video was made from");
  sub->add_option("--width", o->stage.width, "Working width")->capture_default_str();
  sub->add_option("--height", o->stage.height, "Working height")->capture_default_str();
  sub->add_option("--max-frames", o->max_frames, "Track only the first frames");
  sub->add_option("--landmark-model", o->stage.landmark_model, "BlazePose lite, full or heavy on the video")->capture_default_str();
  add_switch(sub, "landmark-mirror", o->stage.landmark_mirror,
             "Average BlazePose's reading of each frame with its reading of the frame mirrored (twice the landmark model's time)");
  add_off_flag(sub, "frames", o->frames, "Do not write frames/*.ply");
  sub->add_flag("--resume", o->stage.tracker.resume, "Continue from <output>/checkpoint.pt when it exists");
  sub->add_option("--checkpoint-every", o->stage.tracker.checkpoint_every, "Iterations between checkpoints")->capture_default_str();
  add_tracker_options(sub, o->stage.tracker);
  add_observation_options(sub, o->stage.observations);
  sub->add_option("-o,--output", o->output, "Output folder")->required();
  commands.push_back({sub, [o] {
    if (fs::exists(o->output) && !fs::is_directory(o->output)) {
      fail(ErrorCode::kBadValue, "tracking", o->output, "the output path exists and is not a folder");
    }
    const pipeline::InputMesh input = pipeline::load_input_mesh(o->mesh, geometry::parse_up_axis(o->up));
    const body::BodyModel model(body::load_body_model(o->model));
    const pipeline::LoadedRegistration registration = pipeline::load_registration(o->registration, model);
    const std::unique_ptr<body::PosePrior> prior = load_prior_option(o->prior, o->model);
    if (!o->camera.empty()) o->stage.camera = pipeline::read_view(o->camera).camera;
    const io::Video video = io::read_video(o->video, o->max_frames);
    spdlog::info("video: {} frames at {} fps, {}x{}", video.frames.size(), video.fps, video.frames[0].width, video.frames[0].height);
    vision::BlazePoseOptions pose_options;
    pose_options.model = o->stage.landmark_model;
    pose_options.mirror_average = o->stage.landmark_mirror;
    vision::BlazePose pose(pose_options);
    fs::create_directories(o->output);
    o->stage.tracker.checkpoint = fs::path(o->output) / "checkpoint.pt";
    const pipeline::TrackedVideo tracked =
        pipeline::track_video(input, model, registration, video.frames, video.fps, pose, prior.get(), o->stage);
    pipeline::write_tracking(o->output, input, model, tracked, o->frames);
    std::fprintf(stderr, "%s", tracked.result.timings.report().c_str());
    spdlog::info("wrote {} (tracking.npz, tracking.json, view.json{})", o->output, o->frames ? ", frames/*.ply" : "");
  }});

  CLI::App* bench = app.get_subcommand("bench");
  struct BenchOptions {
    std::string sequences, json;
    std::vector<std::string> priors;  // "P" (every model) or "MODEL=P"
    bool print_sequences = false;
    eval::TrackingBenchmarkOptions bench;
  };
  auto b = std::make_shared<BenchOptions>();
  b->bench.methods = {"atu", "per_frame", "per_frame_smoothed"};
  CLI::App* tr = bench->add_subcommand(
      "tracking", "The paper's tracking benchmark: reference videos of body models with varied shapes performing CMU "
                  "clips, tracked from their rest mesh; MPJPE, PA-MPJPE, PVE, acceleration error and seconds per method");
  tr->add_option("--sequences", b->sequences, "Sequence definition JSON (default: the built-in version 2 set)");
  tr->add_flag("--print-sequences", b->print_sequences, "Print the built-in sequence definition and exit");
  tr->add_option("--methods", b->bench.methods, "atu, per_frame, per_frame_smoothed, no_temporal (no first or second differences), no_acceleration, no_bending, no_pose_prior, "
                 "no_world, no_world_angles, no_shading, no_filter, no_twist, no_warmup, no_leg_depth, no_limb_bias, no_still_feet, opt_parameters")->capture_default_str();
  tr->add_option("--max-frames", b->bench.max_frames, "Cut every sequence to this many frames (quick runs)");
  tr->add_option("--width", b->bench.width, "Video and working width")->capture_default_str();
  tr->add_option("--height", b->bench.height, "Video and working height")->capture_default_str();
  tr->add_option("--shared", b->bench.shared_dir, "The shared data folder (default: $ATU_SHARED_DATA or ../shared/data)");
  tr->add_option("--prior", b->priors, "Pose prior .npz for every sequence, or MODEL=P for one model's sequences "
                 "(repeatable: --prior default=P --prior makehuman=Q)");
  tr->add_option("--json", b->json, "Also write the results as JSON");
  tr->add_option("--save-tracks", b->bench.tracks_dir, "Also write each sequence's tracked and ground-truth joints, "
                 "vertices and image landmarks to DIR/<sequence>_<method>.npz (tools/track_depth_errors.py, "
                 "tools/landmark_errors.py, tools/compare_tracks.py)");
  tr->add_option("--landmark-model", b->bench.landmark_model, "BlazePose lite, full or heavy on the videos (registration: full)")
      ->capture_default_str();
  add_switch(tr, "landmark-mirror", b->bench.landmark_mirror,
             "Average BlazePose's reading of each video frame with its reading of the frame mirrored (twice the landmark "
             "model's time)");
  add_tracker_options(tr, b->bench.tracker);
  tr->add_option("--per-frame-iterations", b->bench.per_frame_iterations,
                 "Full-fit iterations of per_frame, per_frame_smoothed and opt_parameters, whose frames' own parameters "
                 "move only in the steps whose batch holds them (0: --iterations)")
      ->check(CLI::Range(0, 100000))
      ->capture_default_str();
  add_observation_options(tr, b->bench.observations);
  commands.push_back({tr, [b] {
    if (b->print_sequences) {
      std::printf("%s\n", eval::default_tracking_sequences_json().c_str());
      return;
    }
    const std::vector<eval::TrackingSequence> sequences = eval::load_tracking_sequences(b->sequences);
    if (b->bench.shared_dir.empty()) {
      const char* env = std::getenv("ATU_SHARED_DATA");
      b->bench.shared_dir = env ? env : "../shared/data";
    }
    std::vector<std::unique_ptr<body::PosePrior>> priors;
    nlohmann::json prior_json = nlohmann::json::object();
    b->bench.priors.clear();
    for (const std::string& arg : b->priors) {
      // A path may hold '=', so only a prefix without '/' names a model.
      const size_t eq = arg.find('=');
      const bool named = eq != std::string::npos && arg.substr(0, eq).find('/') == std::string::npos;
      const std::string model = named ? arg.substr(0, eq) : "", path = named ? arg.substr(eq + 1) : arg;
      if (b->bench.priors.count(model)) {
        fail(ErrorCode::kBadValue, "bench tracking", path, "a second --prior for {}", model.empty() ? "every model" : "model " + model);
      }
      priors.push_back(std::make_unique<body::PosePrior>(body::load_pose_prior(path)));
      b->bench.priors[model] = priors.back().get();
      if (eval::prior_serves(sequences, model)) prior_json[model.empty() ? "*" : model] = path;  // a model no sequence uses is left out (warned)
    }
    // The numbers are this machine's: another CPU's BLAS kernels sum in another order (core/machine.h).
    const std::string machine = to_string(describe_machine());
    spdlog::info("bench tracking: machine {}; {} thread{}", machine, num_threads(), num_threads() == 1 ? "" : "s");
    for (size_t k = 0; k < priors.size(); ++k) {
      const auto trained_on = priors[k]->metadata.find("machine");
      if (trained_on != priors[k]->metadata.end() && trained_on->second != machine) {
        spdlog::warn("bench tracking: the prior {} was trained on another machine ({}); the numbers will match neither "
                     "that machine's nor this one's with a prior trained here", b->priors[k], trained_on->second);
      }
    }
    vision::BlazePose pose;
    const eval::TrackingBenchmarkResult r = eval::run_tracking_benchmark(sequences, pose, b->bench);
    std::printf("%s", r.table().c_str());
    if (!b->json.empty()) {
      nlohmann::json j = r.to_json();
      j["priors"] = prior_json;  // which prior served which model ("*": every model without its own)
      j["machine"] = machine_json();
      j["iterations"] = {{"atu", b->bench.tracker.iterations}, {"atu_refine", fit::refine_iterations_of(b->bench.tracker)},
                         {"per_frame", eval::method_options("per_frame", b->bench.tracker, b->bench.per_frame_iterations).iterations}};
      emit_json(j.dump(2), b->json);
    }
  }});
}

}  // namespace atu::cli
