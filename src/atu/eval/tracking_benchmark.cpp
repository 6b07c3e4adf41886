#include "atu/eval/tracking_benchmark.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <random>

#include <fmt/format.h>

#include "atu/body/body_motion.h"
#include "atu/body/model_spec.h"
#include "atu/body/retarget.h"
#include "atu/core/atomic_file.h"
#include "atu/core/error.h"
#include "atu/core/log.h"
#include "atu/core/timer.h"
#include "atu/fit/binding.h"
#include "atu/fit/registration.h"
#include "atu/fit/temporal_filter.h"
#include "atu/fit/tracking_observations.h"
#include "atu/generate/mocap_reference.h"
#include "atu/io/bvh.h"
#include "atu/io/npy.h"
#include "atu/render/project.h"
#include "atu/vision/multiview_landmarks.h"

namespace atu::eval {
namespace {

constexpr const char* kStage = "bench tracking";

// The benchmark's definition: six 5-s sequences over the four CMU clips a fresh machine and
// CI have (Debian's assimp-testmodels, ../shared/data/mocap), two body models, seeded shapes.
// Version 2 keeps version 1's sequences and asks that no prior has trained on the frames a
// sequence shows (`atu prior train --hold-out benchmark`); the run reports what each prior saw.
constexpr const char* kDefaultSequences = R"({
  "version": 2,
  "sequences": [
    {"name": "walk_default",     "model": "default",   "clip": "debian:01_01.bvh",      "start_s": 1.0, "shape_seed": 0},
    {"name": "jump_default",     "model": "default",   "clip": "debian:01_03.bvh",      "start_s": 2.0, "shape_seed": 11},
    {"name": "boxing_default",   "model": "default",   "clip": "debian:Boxing_Toes.bvh", "start_s": 1.0, "shape_seed": 12},
    {"name": "dance_default",    "model": "default",   "clip": "shared:mocap/131_01.bvh", "start_s": 2.0, "shape_seed": 13},
    {"name": "dance_makehuman",  "model": "makehuman", "clip": "shared:mocap/131_03.bvh", "start_s": 2.0, "shape_seed": 14},
    {"name": "walk_makehuman",   "model": "makehuman", "clip": "debian:01_01.bvh",      "start_s": 6.0, "shape_seed": 15}
  ]
})";

torch::Tensor normalise(const torch::Tensor& x, const geometry::Normalization& n) {  // (...,3) model -> normalised
  const torch::Tensor R = torch::from_blob(const_cast<float*>(n.rotation.data()), {3, 3}, torch::kFloat32).clone().t();
  // Eigen is column-major: the blob read row-major is R^T, so .t() gives R.
  const torch::Tensor o = torch::tensor({n.offset.x(), n.offset.y(), n.offset.z()});
  return n.scale * torch::matmul(x, R.t()) + o;
}

MatX3f matrix_of(const torch::Tensor& t) {
  const torch::Tensor c = t.detach().contiguous().to(torch::kFloat32);
  return Eigen::Map<const MatX3f>(c.data_ptr<float>(), c.size(0), 3);
}

std::filesystem::path clip_path(const std::string& clip, const std::filesystem::path& debian, const std::filesystem::path& shared) {
  if (clip.rfind("debian:", 0) == 0) return debian / "BVH" / clip.substr(7);
  if (clip.rfind("shared:", 0) == 0) return shared / clip.substr(7);
  return clip;
}

}  // namespace

std::string default_tracking_sequences_json() { return kDefaultSequences; }

std::vector<TrackingSequence> load_tracking_sequences(const std::filesystem::path& file) {
  if (file.empty()) return parse_tracking_sequences(kDefaultSequences, "built-in");
  return parse_tracking_sequences(read_file(file, kStage), file.string());
}

bool prior_serves(const std::vector<TrackingSequence>& sequences, const std::string& model) {
  return model.empty() ||
         std::any_of(sequences.begin(), sequences.end(), [&](const TrackingSequence& s) { return s.model == model; });
}

std::vector<body::ClipWindow> sequence_windows(const std::vector<TrackingSequence>& sequences) {
  std::vector<body::ClipWindow> windows;
  for (const TrackingSequence& s : sequences) {
    // The file name the prior's data records, without the "debian:" or "shared:" root.
    const std::filesystem::path clip = clip_path(s.clip, "", "");
    windows.push_back({clip.filename().string(), s.start_s, s.start_s + s.duration_s});
  }
  return windows;
}

std::vector<TrackingSequence> parse_tracking_sequences(const std::string& text, const std::string& source) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const std::exception& e) {
    fail(ErrorCode::kBadFormat, kStage, source, "not JSON: {}", e.what());
  }
  if (!j.contains("sequences") || !j["sequences"].is_array() || j["sequences"].empty()) {
    fail(ErrorCode::kBadFormat, kStage, source, "expected {{\"sequences\": [{{\"name\", \"model\", \"clip\", ...}}]}}");
  }
  std::vector<TrackingSequence> out;
  for (const auto& s : j["sequences"]) {
    TrackingSequence t;
    if (!s.contains("name") || !s.contains("clip")) fail(ErrorCode::kBadFormat, kStage, source, "a sequence lacks name or clip");
    t.name = s["name"].get<std::string>();
    t.clip = s["clip"].get<std::string>();
    t.model = s.value("model", t.model);
    t.start_s = s.value("start_s", t.start_s);
    t.duration_s = s.value("duration_s", t.duration_s);
    t.fps = s.value("fps", t.fps);
    t.shape_seed = s.value("shape_seed", t.shape_seed);
    if (!(t.duration_s > 0) || !(t.fps > 0)) fail(ErrorCode::kBadValue, kStage, source, "{}: duration and fps must be > 0", t.name);
    out.push_back(t);
  }
  return out;
}

fit::TrackerOptions method_options(const std::string& method, const fit::TrackerOptions& atu, int per_frame_iterations) {
  fit::TrackerOptions o = atu;
  if (method == "atu") return o;
  if (method == "per_frame" || method == "per_frame_smoothed") {
    o.trajectory.kind = fit::TrajectoryKind::kPerFrame;
    o.temporal_weight = 0;
    o.acceleration_weight = 0;
    o.still_feet_weight = 0;
    o.output_smoothing_s = 0;  // no temporal model at all; "smoothed" filters its joints afterwards
  } else if (method == "opt_parameters") {
    o.trajectory.kind = fit::TrajectoryKind::kPerFrame;
  } else if (method == "no_temporal") {  // no temporal regularisation at all (first and second differences)
    o.temporal_weight = 0;
    o.acceleration_weight = 0;
    o.still_feet_weight = 0;
  } else if (method == "no_acceleration") {
    o.acceleration_weight = 0;
  } else if (method == "no_bending") {
    o.bending_weight = 0;
  } else if (method == "no_pose_prior") {
    o.pose_weight = 0;
  } else if (method == "no_world") {
    o.world_weight = 0;  // without the 3D landmarks: neither their points nor their angles
    o.world_twist_weight = 0;
    o.world_heading_weight = 0;
  } else if (method == "no_world_angles") {
    o.world_twist_weight = 0;  // the 3D landmarks' points only
    o.world_heading_weight = 0;
  } else if (method == "no_shading") {
    o.shading_weight = 0;
  } else if (method == "no_filter") {
    o.output_smoothing_s = 0;  // the trajectory's output as the MLPs give it
  } else if (method == "no_twist") {
    o.twist_weight = 0;  // per-joint limits only
  } else if (method == "no_warmup") {
    o.warmup_epochs = 0;  // the full fit from the registration
  } else if (method == "no_still_feet") {
    o.still_feet_weight = 0;
  } else if (method == "no_limb_bias") {
    o.landmark_bias_follows_limbs = false;  // frame 0's landmark bias fixed in the image for every point
  } else if (method == "no_leg_depth") {
    o.world_leg_depth = false;  // the legs' frame-0 depth difference fades like the other points'
  } else {
    fail(ErrorCode::kBadValue, kStage, "", "unknown method '{}' (atu, per_frame, per_frame_smoothed, no_temporal, "
         "no_acceleration, no_bending, no_pose_prior, no_world, no_world_angles, no_shading, no_filter, no_twist, no_warmup, "
         "no_leg_depth, no_limb_bias, no_still_feet, opt_parameters){}", method, method.find(',') != std::string::npos ? "; separate names with spaces, not commas" : "");
  }
  if (per_frame_iterations > 0 && o.trajectory.kind == fit::TrajectoryKind::kPerFrame) o.iterations = per_frame_iterations;
  return o;
}

MotionErrors TrackingBenchmarkResult::mean(size_t m) const {
  MotionErrors e;
  const auto& r = results[m];
  for (const auto& s : r) {
    e.mpjpe += s.errors.mpjpe / r.size();
    e.pa_mpjpe += s.errors.pa_mpjpe / r.size();
    e.pve += s.errors.pve / r.size();
    e.accel += s.errors.accel / r.size();
    e.accel_mm_per_frame2 += s.errors.accel_mm_per_frame2 / r.size();
    e.truth_accel += s.errors.truth_accel / r.size();
    e.tracked_accel += s.errors.tracked_accel / r.size();
    e.depth_error += s.errors.depth_error / r.size();
    e.image_plane_error += s.errors.image_plane_error / r.size();
    e.first_frame_mpjpe += s.errors.first_frame_mpjpe / r.size();
  }
  return e;
}

double TrackingBenchmarkResult::mean_seconds(size_t m) const {
  double s = 0;
  for (const auto& r : results[m]) s += r.seconds / results[m].size();
  return s;
}

std::string TrackingBenchmarkResult::table() const {
  std::string s = fmt::format("{:<20} {:>9} {:>9} {:>9} {:>11} {:>9}\n", "method", "MPJPE m", "PA-MPJPE", "PVE m",
                              "Accel m/s2", "seconds");
  for (size_t m = 0; m < methods.size(); ++m) {
    const MotionErrors e = mean(m);
    s += fmt::format("{:<20} {:>9.4f} {:>9.4f} {:>9.4f} {:>11.3f} {:>9.1f}\n", methods[m], e.mpjpe, e.pa_mpjpe, e.pve,
                     e.accel, mean_seconds(m));
  }
  if (!results.empty() && !results[0].empty()) {
    MotionErrors init;
    for (const auto& r : results[0]) {
      init.mpjpe += r.initial.mpjpe / results[0].size();
      init.pve += r.initial.pve / results[0].size();
    }
    s += fmt::format("(registration pose held for every frame: MPJPE {:.4f} m, PVE {:.4f} m; {} sequences)\n", init.mpjpe,
                     init.pve, sequences.size());
    s += fmt::format("(the truth's own acceleration, the accel error of a track without any: {:.3f} m/s^2)\n",
                     mean(0).truth_accel);
  }
  // What the divergence guard saw, where it saw anything.
  for (size_t m = 0; m < methods.size(); ++m) {
    for (size_t q = 0; q < results[m].size(); ++q) {
      const MethodSequenceResult& r = results[m][q];
      if (r.restarts > 0 || r.refits > 0 || r.frames_poorly_fit > 0) {
        s += fmt::format("({} / {}: {} warm-ups and {} whole fits started again, {} frames poorly fit)\n", methods[m],
                         sequences[q].name, r.restarts, r.refits, r.frames_poorly_fit);
      }
      if (r.refine_iterations_rejected > 0) {
        s += fmt::format("({} / {}: the divergence guard did not keep the per-frame refinement's {} iterations)\n",
                         methods[m], sequences[q].name, r.refine_iterations_rejected);
      }
      if (r.converged) {
        s += fmt::format("({} / {}: stopped as converged after {} iterations)\n", methods[m], sequences[q].name,
                         r.iterations);
      }
    }
  }
  return s;
}

nlohmann::json TrackingBenchmarkResult::to_json() const {
  nlohmann::json methods_json = nlohmann::json::object();
  const auto errors_json = [](const MotionErrors& e) {
    return nlohmann::json{{"mpjpe", e.mpjpe}, {"pa_mpjpe", e.pa_mpjpe}, {"pve", e.pve}, {"accel", e.accel},
                          {"accel_mm_per_frame2", e.accel_mm_per_frame2}, {"depth_error", e.depth_error},
                          {"image_plane_error", e.image_plane_error}, {"first_frame_mpjpe", e.first_frame_mpjpe},
                          {"truth_accel", e.truth_accel}, {"tracked_accel", e.tracked_accel}};
  };
  for (size_t m = 0; m < methods.size(); ++m) {
    nlohmann::json j = errors_json(mean(m));
    j["seconds"] = mean_seconds(m);
    nlohmann::json per = nlohmann::json::array();
    for (size_t s = 0; s < results[m].size(); ++s) {
      nlohmann::json r = errors_json(results[m][s].errors);
      r["sequence"] = sequences[s].name;
      r["seconds"] = results[m][s].seconds;
      r["initial"] = errors_json(results[m][s].initial);
      r["timings"] = results[m][s].timings;
      r["landmark_fit"] = results[m][s].landmark_fit;
      r["frames_poorly_fit"] = results[m][s].frames_poorly_fit;
      r["restarts"] = results[m][s].restarts;
      r["refits"] = results[m][s].refits;
      r["iterations"] = results[m][s].iterations;
      r["refine_iterations"] = results[m][s].refine_iterations;
      r["refine_iterations_rejected"] = results[m][s].refine_iterations_rejected;
      r["converged"] = results[m][s].converged;
      per.push_back(r);
    }
    j["per_sequence"] = per;
    methods_json[methods[m]] = j;
  }
  nlohmann::json seq = nlohmann::json::array();
  for (size_t s = 0; s < sequences.size(); ++s) {
    const TrackingSequence& t = sequences[s];
    seq.push_back({{"name", t.name}, {"model", t.model}, {"clip", t.clip}, {"start_s", t.start_s}, {"duration_s", t.duration_s},
                   {"fps", t.fps}, {"shape_seed", t.shape_seed},
                   {"registration_seconds", s < registration_seconds.size() ? registration_seconds[s] : 0.0},
                   {"observation_seconds", s < observation_seconds.size() ? observation_seconds[s] : 0.0},
                   {"frames_without_person", s < frames_without_person.size() ? frames_without_person[s] : 0},
                   {"frames_mirrored", s < frames_mirrored.size() ? frames_mirrored[s] : 0},
                   {"prior_frames_seen", s < prior_frames_seen.size() ? prior_frames_seen[s] : 0}});
  }
  return {{"methods", methods_json},
          {"units", {{"mpjpe", "m, pelvis aligned, no Procrustes"},
                     {"pa_mpjpe", "m, per-frame similarity (Procrustes) alignment"},
                     {"pve", "m, pelvis aligned, body-model vertices"},
                     {"accel", "m/s^2 at the sequence fps (second differences of the 24 SMPL joints)"},
                     {"accel_mm_per_frame2", "mm/frame^2 (WHAM's unit)"},
                     {"truth_accel", "m/s^2, the truth's own mean |acceleration|: the accel error of a track without any"},
                     {"tracked_accel", "m/s^2, the track's own mean |acceleration|"},
                     {"depth_error", "m, mean |camera-depth component| of the root-relative joint error"},
                     {"image_plane_error", "m, mean image-plane component of the root-relative joint error"},
                     {"first_frame_mpjpe", "m, frame 0 (the registration, where tracking starts)"},
                     {"seconds", "tracking only, per sequence"},
                     {"landmark_fit", "image heights, the median frame's median distance of the observed landmarks from the "
                                      "tracked body's (the divergence guard's measure)"},
                     {"frames_poorly_fit", "frames whose landmark distance exceeds the guard's threshold"},
                     {"restarts", "warm-ups the divergence guard started again (in the fit returned)"},
                     {"refits", "whole fits the divergence guard started again"},
                     {"iterations", "done by the fit returned, its warm-up's and its per-frame refinement's included"},
                     {"refine_iterations", "of those, the per-frame refinement's (atu's --refine-iterations)"},
                     {"refine_iterations_rejected", "a per-frame refinement's that the divergence guard did not keep "
                                                    "(not in iterations; its time is in seconds)"},
                     {"converged", "whether the fit returned stopped early, its loss settled"},
                     {"prior_frames_seen", "frames of the sequence its prior trained on (-1: the prior does not say; "
                                           "version 2 asks for 0)"}}},
          {"sequences", seq}};
}

const body::PosePrior* TrackingBenchmarkOptions::prior_for(const std::string& model) const {
  auto it = priors.find(model);
  if (it == priors.end()) it = priors.find("");
  return it == priors.end() ? nullptr : it->second;
}

TrackingVideo make_tracking_video(const body::BodyModel& model, const TrackingSequence& seq, const TrackingBenchmarkOptions& options) {
  TrackingVideo video;
  const std::filesystem::path clip = clip_path(seq.clip, options.debian_models_dir, options.shared_dir);
  body::RetargetOptions retarget;
  retarget.fps = seq.fps;
  retarget.start_s = seq.start_s;
  retarget.duration_s = seq.duration_s;
  body::BodyMotion motion = body::retarget_bvh(io::read_bvh(clip), model.data(), retarget);
  if (options.max_frames > 0 && motion.num_frames() > options.max_frames) motion = motion.slice(0, options.max_frames);
  torch::Tensor betas = torch::zeros({model.num_shapes()});
  if (seq.shape_seed != 0) {
    std::mt19937 rng(static_cast<uint32_t>(seq.shape_seed));
    std::normal_distribution<float> normal(0.0f, 1.0f);
    for (int s = 0; s < model.num_shapes(); ++s) betas[s] = std::clamp(normal(rng), -2.0f, 2.0f);
  }
  motion.betas = betas;
  generate::MocapReferenceOptions ref_options;
  ref_options.camera.width = options.width;
  ref_options.camera.height = options.height;
  video.reference = generate::plan_mocap_reference(model, motion, ref_options);
  const generate::MocapReference& ref = video.reference;
  const int T = ref.motion.num_frames();
  spdlog::info("bench tracking: {} ({}, {}, {} frames)", seq.name, model.data().name, clip.filename().string(), T);
  for (int k = 0; k < T; ++k) video.frames.push_back(generate::render_reference_frame(model, ref, k));
  {
    torch::NoGradGuard no_grad;
    const body::BodyOutput gt = body::pose_motion(model, ref.motion);
    video.gt_vertices = normalise(gt.vertices, ref.normalization);
    video.gt_joints = normalise(model.smpl_joints(gt), ref.normalization);
    video.gt_landmarks = normalise(model.blazepose_landmarks(gt), ref.normalization);
  }
  return video;
}

TrackingBenchmarkResult run_tracking_benchmark(const std::vector<TrackingSequence>& sequences, vision::BlazePose& pose,
                                               const TrackingBenchmarkOptions& options) {
  TrackingBenchmarkResult result;
  result.sequences = sequences;
  result.methods = options.methods;
  result.results.assign(options.methods.size(), {});
  std::map<std::string, std::unique_ptr<body::BodyModel>> models;
  const auto spec_of = [&](const TrackingSequence& seq) {
    return seq.model == "makehuman" ? "makehuman:" + (options.shared_dir / "makehuman").string() : seq.model;
  };
  // Every method, model and clip up front, so a bad definition fails before hours of tracking.
  for (const std::string& method : options.methods) method_options(method, options.tracker, options.per_frame_iterations);
  for (const TrackingSequence& seq : sequences) {
    auto& slot = models[spec_of(seq)];
    if (!slot) slot = std::make_unique<body::BodyModel>(body::load_body_model(spec_of(seq)));
    if (const body::PosePrior* prior = options.prior_for(seq.model)) {
      try {
        prior->model_joints(slot->data());
      } catch (const Error& e) {
        fail(ErrorCode::kUnsupported, kStage, seq.name, "the prior given for model {} does not fit it: {}", seq.model, e.message());
      }
    }
    const std::filesystem::path clip = clip_path(seq.clip, options.debian_models_dir, options.shared_dir);
    if (!std::filesystem::exists(clip)) fail(ErrorCode::kNotFound, kStage, clip.string(), "sequence {}: clip not found", seq.name);
    // The retargeting ends a sequence at the clip's end without a word, and a shorter sequence
    // is not the protocol's (one output frame of slack: a dropped calibration frame, rounding).
    // A cut (--max-frames) needs only its own frames.
    const io::BvhMotion bvh = io::read_bvh(clip);
    const double available_s = (bvh.num_frames() - 1) * bvh.frame_time - seq.start_s;
    const double needed_s = options.max_frames > 0 ? std::min(seq.duration_s, options.max_frames / seq.fps) : seq.duration_s;
    if (available_s + 1.0 / seq.fps < needed_s) {
      fail(ErrorCode::kBadValue, kStage, clip.string(),
           "sequence {}: the clip holds {:.2f} s after its start_s {:.2f} s, the sequence asks for {:.2f} s (give an earlier "
           "start_s or a shorter duration_s)",
           seq.name, std::max(0.0, available_s), seq.start_s, needed_s);
    }
  }
  // A prior that trained on a sequence's frames regularises the track towards the answer.
  for (size_t s = 0; s < sequences.size(); ++s) {
    const body::PosePrior* prior = options.prior_for(sequences[s].model);
    const int seen = prior ? body::frames_trained_in(*prior, sequence_windows({sequences[s]})[0]) : 0;
    result.prior_frames_seen.push_back(seen);
    if (seen > 0) {
      spdlog::warn("bench tracking: {}: its prior trained on {} of the frames it shows, so its numbers are not those of "
                   "unseen motion (train one with `atu prior train --hold-out benchmark`)", sequences[s].name, seen);
    } else if (seen < 0) {
      spdlog::warn("bench tracking: {}: its prior does not record its training data (a converted VPoser's AMASS holds "
                   "CMU's clips), so it may have seen this motion", sequences[s].name);
    }
  }
  // A misspelt model would silently leave its sequences without a prior, so a name that is no body
  // model is refused; a real model that this set does not use (one flag set serving several
  // sequence files) is only said.
  for (const auto& [model_name, prior] : options.priors) {
    if (prior_serves(sequences, model_name)) continue;
    if (!body::is_body_model_spec(model_name)) {
      fail(ErrorCode::kBadValue, kStage, "", "a prior is given for model '{}', which is no body model and no sequence uses",
           model_name);
    }
    spdlog::warn("bench tracking: the prior given for model '{}' is not used: no sequence of this set is of that model",
                 model_name);
  }
  vision::BlazePoseOptions video_pose_options;
  video_pose_options.model = options.landmark_model;
  video_pose_options.mirror_average = options.landmark_mirror;
  vision::BlazePose video_pose(video_pose_options);
  for (const TrackingSequence& seq : sequences) {
    const body::BodyModel& model = *models[spec_of(seq)];
    const body::PosePrior* prior = options.prior_for(seq.model);
    const TrackingVideo video = make_tracking_video(model, seq, options);
    const generate::MocapReference& ref = video.reference;
    const std::vector<Image>& frames = video.frames;
    const torch::Tensor &gt_vertices = video.gt_vertices, &gt_joints = video.gt_joints, &gt_landmarks = video.gt_landmarks;
    const int T = ref.motion.num_frames();
    // The input: the rest mesh, normalised as any input is (frame 0 shows exactly it).
    const MatX3f input = matrix_of(gt_vertices[0]);
    const MatX3i& faces = model.data().faces;
    Stopwatch watch;
    const vision::MultiViewLandmarks landmarks = vision::triangulate_mesh_landmarks(input, faces, pose);
    const fit::Registration registration = fit::register_body(model, input, landmarks, prior);
    const fit::Binding binding = fit::bind_mesh(input, faces, registration.body_vertices, faces);
    result.registration_seconds.push_back(watch.seconds());
    watch.reset();
    fit::ObservationReport report;
    const fit::TrackingObservations obs = fit::make_tracking_observations(frames, seq.fps, ref.camera, video_pose, options.observations, &report);
    result.observation_seconds.push_back(watch.seconds());
    result.frames_without_person.push_back(report.frames_without_person);
    result.frames_mirrored.push_back(static_cast<int>(report.mirrored.size()));
    const double to_metres = 1.0 / ref.normalization.scale;
    const torch::Tensor cam_from_world = render::cam_from_world_rotations({ref.camera}, 1, torch::kFloat32)[0];  // (3,3)
    const auto errors = [&](const torch::Tensor& joints, const torch::Tensor& vertices) {
      MotionErrors e = motion_errors(joints * to_metres, gt_joints * to_metres, vertices * to_metres, gt_vertices * to_metres,
                                     seq.fps, 0, cam_from_world);
      return e;
    };
    const torch::Tensor init_joints = torch::from_blob(const_cast<float*>(registration.body_joints.data()), {1, 24, 3}).expand({T, 24, 3});
    const torch::Tensor init_vertices =
        torch::from_blob(const_cast<float*>(registration.body_vertices.data()), {1, model.num_vertices(), 3}).expand({T, -1, 3});
    const MotionErrors initial = errors(init_joints, init_vertices);
    // r: the fit, whose pose, global rotation, landmarks and landmark targets are saved too; null for
    // a filtered baseline, which has none of them.
    const auto save_tracks = [&](const std::string& method, const torch::Tensor& joints, const torch::Tensor& vertices,
                                 const fit::TrackingResult* r) {
      if (options.tracks_dir.empty()) return;
      const auto array = [](const torch::Tensor& t) {  // float32, C order
        const torch::Tensor c = t.detach().contiguous().to(torch::kFloat32);
        return io::make_array(std::vector<int64_t>(c.sizes().begin(), c.sizes().end()),
                              std::vector<float>(c.data_ptr<float>(), c.data_ptr<float>() + c.numel()));
      };
      std::filesystem::create_directories(options.tracks_dir);
      io::NpzArchive arrays = {
          {"joints", array(joints * to_metres)},          {"gt_joints", array(gt_joints * to_metres)},
          {"vertices", array(vertices * to_metres)},      {"gt_vertices", array(gt_vertices * to_metres)},
          {"cam_from_world", array(cam_from_world)},      {"landmarks", array(obs.landmarks)},
          {"gt_landmarks", array(gt_landmarks * to_metres)}};  // the truth's BlazePose points, world axes
      // BlazePose's metric landmarks as the video gave them (metres, camera axes, hip-centred).
      if (obs.world_landmarks.defined()) arrays.emplace("world_landmarks", array(obs.world_landmarks));
      // Pixels of the conditioning camera (the landmarks'): the truth's and the track's BlazePose points.
      arrays.emplace("gt_landmarks_px", array(render::project_vertices(gt_landmarks, {obs.camera}).pixels));
      if (r) {
        arrays.emplace("pose", array(r->pose));  // axis-angle, local to each parent
        arrays.emplace("global_rotation", array(r->global_rotation));
        arrays.emplace("body_landmarks_px", array(render::project_vertices(r->body_landmarks, {obs.camera}).pixels));
        arrays.emplace("landmark_targets", array(r->landmark_targets));  // pixels, confidence
      }
      io::write_npz(options.tracks_dir / (seq.name + "_" + method + ".npz"), arrays);
    };
    std::map<std::string, fit::TrackingResult> done;
    std::map<std::string, double> seconds;
    const auto run = [&](const std::string& method) -> const fit::TrackingResult& {
      auto it = done.find(method);
      if (it != done.end()) return it->second;
      spdlog::info("bench tracking: {} / {}", seq.name, method);
      Stopwatch w;
      fit::TrackingResult r = fit::track(model, registration, binding, input, faces, obs, prior,
                                         method_options(method, options.tracker, options.per_frame_iterations));
      seconds[method] = w.seconds();
      return done.emplace(method, std::move(r)).first->second;
    };
    const auto guard_view = [](const fit::TrackingResult& r, MethodSequenceResult& msr) {
      msr.landmark_fit = r.landmark_fit.median;
      msr.frames_poorly_fit = static_cast<int>(r.landmark_fit.poor.size());
      msr.restarts = r.restarts;
      msr.refits = r.refits;
      msr.iterations = r.iterations;
      msr.refine_iterations = r.refine_iterations;
      msr.refine_iterations_rejected = r.refine_iterations_rejected;
      msr.converged = r.converged;
    };
    for (size_t m = 0; m < options.methods.size(); ++m) {
      const std::string& method = options.methods[m];
      MethodSequenceResult msr;
      msr.initial = initial;
      if (method == "per_frame_smoothed") {
        const fit::TrackingResult& r = run("per_frame");
        const torch::Tensor joints = fit::gaussian_smooth_in_time(r.body_joints, 2.0, fit::SequenceEdges::kClamp),
                            vertices = fit::gaussian_smooth_in_time(r.body_vertices, 2.0, fit::SequenceEdges::kClamp);
        msr.errors = errors(joints, vertices);
        save_tracks(method, joints, vertices, nullptr);
        msr.seconds = seconds["per_frame"];
        msr.timings = r.timings.report();
        guard_view(r, msr);
      } else {
        const fit::TrackingResult& r = run(method);
        msr.errors = errors(r.body_joints, r.body_vertices);
        save_tracks(method, r.body_joints, r.body_vertices, &r);
        msr.seconds = seconds[method];
        msr.timings = r.timings.report();
        guard_view(r, msr);
      }
      spdlog::info("bench tracking: {} / {}: MPJPE {:.4f} m (depth {:.4f}, image plane {:.4f}, frame 0 {:.4f}), PVE {:.4f} m, "
                   "accel {:.3f} m/s^2 (the truth's own {:.2f}, the track's {:.2f}; initial MPJPE {:.4f}), {:.1f} s; "
                   "landmarks {:.1f} px off (median frame), {} frames poorly fit, {} restarts, {} refits; {} iterations{}",
                   seq.name, method, msr.errors.mpjpe, msr.errors.depth_error, msr.errors.image_plane_error,
                   msr.errors.first_frame_mpjpe, msr.errors.pve, msr.errors.accel, msr.errors.truth_accel,
                   msr.errors.tracked_accel, initial.mpjpe, msr.seconds, msr.landmark_fit * options.height,
                   msr.frames_poorly_fit, msr.restarts, msr.refits, msr.iterations, msr.converged ? " (converged)" : "");
      result.results[m].push_back(msr);
    }
  }
  return result;
}

}  // namespace atu::eval
