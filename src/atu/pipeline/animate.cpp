#include "atu/pipeline/animate.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>

#include <fmt/format.h>

#include "atu/body/model_spec.h"
#include "atu/body/retarget.h"
#include "atu/core/atomic_file.h"
#include "atu/core/digest.h"
#include "atu/core/error.h"
#include "atu/core/log.h"
#include "atu/generate/builtin_clips.h"
#include "atu/generate/command_generator.h"
#include "atu/generate/mocap_reference.h"
#include "atu/generate/prompt.h"
#include "atu/generate/video_generator.h"
#include "atu/io/bvh.h"
#include "atu/io/image_io.h"
#include "atu/io/npy.h"
#include "atu/io/video_io.h"
#include "atu/pipeline/npz_tensor.h"
#include "atu/pipeline/stage_manifest.h"
#include "atu/pipeline/view.h"
#include "atu/render/shade.h"

namespace atu::pipeline {
namespace {

namespace fs = std::filesystem;
constexpr const char* kStage = "animate";

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// Everything the tracker's result depends on, as text for the stage digest.
std::string tracker_settings(const TrackingStageOptions& t) {
  const fit::TrackerOptions& o = t.tracker;
  return fmt::format("{} {} {} {} {:g} {:g} {} {:g} {:g} {:g} {:g} {:g} {:g} {:g} {:g} {} {:g} {} {} {} {} {} {:g} {} {:g} {:g} {} {:g} {:g} {:g} {} {:g} {:g} {:g} {:g} {:g} {:g} {:g} {:g} {:g} {} {} {:g} {:g} {} {:g} {:g} {:g} {} {} {:g} {:g} {:g} {:g} {:g} {} {:g} {:g}",
                     t.width, t.height, o.iterations, o.batch, o.learning_rate, o.per_frame_learning_rate, o.offsets,
                     o.joint_weight, o.silhouette_weight, o.temporal_weight, o.bending_weight, o.pose_weight,
                     o.limit_weight, o.arap_weight, o.gm_sigma, o.converge_window, o.trajectory.output_scale,
                     static_cast<int>(o.trajectory.kind), o.trajectory.hidden, o.trajectory.layers,
                     o.calibrate_landmarks, o.debias_silhouette, t.observations.silhouette_scale, o.seed,
                     o.world_weight, o.world_sigma, t.landmark_model, o.shading_weight, o.shading.charbonnier,
                     o.shading.interior, o.shading.fit_gain, o.learning_rate_end, o.acceleration_weight,
                     o.output_smoothing_s, o.twist_weight, o.warmup_epochs, o.world_dead_zone, o.world_twist_weight,
                     o.world_heading_weight, o.world_angle_zone_deg, o.world_angle_window, t.observations.repair_mirrored,
                     o.poor_fit_threshold, o.diverged_fraction, o.restarts, o.floor_weight, o.floor_tolerance,
                     o.refit_fraction, o.refits, o.world_leg_depth, o.still_feet_weight,
                     o.foot_contacts.still_speed, o.foot_contacts.height_zone, o.world_leg_dead_zone,
                     o.shading_leg_weight, o.landmark_bias_follows_limbs, o.world_spine_keep, o.world_arm_dead_zone,
                     o.shading.occlusion_margin, o.shading.occlusion_step) +
         (o.average_tail > 0 ? fmt::format(" average {:g}", o.average_tail) : std::string()) +
         (fit::refine_iterations_of(o) > 0 ? fmt::format(" refine {} {:g}", fit::refine_iterations_of(o), o.refine_learning_rate)
                                            : std::string()) +
         (t.landmark_mirror ? " mirror" : "");
}

fs::path clip_path(const AnimateOptions& o, double* start_s, std::string* reason) {
  if (!o.motion.empty() && fs::path(o.motion).extension() == ".bvh") {
    *start_s = 0;
    *reason = "clip " + o.motion;
    return o.motion;
  }
  const generate::BuiltinClip& clip = o.motion.empty() ? generate::clip_for_prompt(o.prompt, reason)
                                                       : generate::builtin_clip(o.motion);
  if (!o.motion.empty()) *reason = "built-in clip '" + clip.name + "' (" + clip.description + ")";
  *start_s = clip.start_s;
  const fs::path path = generate::builtin_clip_dir() / clip.file;
  if (!fs::exists(path)) {
    fail(ErrorCode::kNotFound, "generate (mocap)", path.string(),
         "the built-in clips come with Debian's assimp-testmodels package (run ./setup.sh), or give --motion FILE.bvh");
  }
  return path;
}

void check_options(const AnimateOptions& o) {
  if (o.output.empty()) fail(ErrorCode::kBadValue, kStage, "", "no output folder (-o)");
  if (fs::exists(o.output) && !fs::is_directory(o.output)) {
    fail(ErrorCode::kBadValue, kStage, o.output.string(), "the output path exists and is not a folder");
  }
  if (o.backend != "mocap" && o.backend != "video" && o.backend != "command") {
    fail(ErrorCode::kUnsupported, kStage, "", "unknown backend '{}' (video, command, mocap)", o.backend);
  }
  if (o.backend == "video" && o.video.empty()) fail(ErrorCode::kBadValue, kStage, "", "backend video needs --video FILE|FOLDER");
  if (o.backend == "video" && !fs::exists(o.video)) fail(ErrorCode::kNotFound, kStage, o.video.string(), "no such video or frame folder");
  if (o.backend == "command" && o.command.empty()) fail(ErrorCode::kBadValue, kStage, "", "backend command needs --command TEMPLATE");
  if (!(o.fps > 0 && o.fps <= 240)) fail(ErrorCode::kBadValue, kStage, "", "--fps must be in (0, 240]");
  if (!(o.duration_s > 0)) fail(ErrorCode::kBadValue, kStage, "", "--duration must be positive");
  if (o.width < 16 || o.height < 16) fail(ErrorCode::kBadValue, kStage, "", "--width/--height must be at least 16");
}

}  // namespace

const std::vector<std::string>& animate_stages() {
  static const std::vector<std::string> stages = {"prepare", "registration", "video", "tracking", "export"};
  return stages;
}

eval::MotionErrors evaluate_against_ground_truth(const body::BodyModel& model, const TrackedMotion& motion,
                                                 const fs::path& gt_path) {
  torch::NoGradGuard no_grad;
  const io::NpzArchive gt = io::read_npz(gt_path);
  const torch::Tensor scale = read_npz_tensor(gt, "normalization_scale", gt_path, kStage);
  const torch::Tensor rotation = read_npz_tensor(gt, "normalization_rotation", gt_path, kStage);
  const torch::Tensor offset = read_npz_tensor(gt, "normalization_offset", gt_path, kStage);
  const torch::Tensor gt_vertices = read_npz_tensor(gt, "vertices", gt_path, kStage);
  const torch::Tensor gt_joints = read_npz_tensor(gt, "smpl_joints", gt_path, kStage);
  const int64_t T = std::min<int64_t>(motion.frames(), gt_joints.size(0));
  auto normalise = [&](const torch::Tensor& x) { return scale * torch::matmul(x, rotation.t()) + offset; };
  const int64_t B = T;
  const body::BodyOutput body =
      model.forward(motion.betas.view({1, -1}).expand({B, -1}), motion.pose.slice(0, 0, T), motion.global_rotation.slice(0, 0, T),
                    motion.translation.slice(0, 0, T), torch::full({B}, static_cast<float>(motion.scale)));
  const double to_metres = 1.0 / scale.item<double>();
  return eval::motion_errors(model.smpl_joints(body) * to_metres, normalise(gt_joints.slice(0, 0, T)) * to_metres,
                             body.vertices * to_metres, normalise(gt_vertices.slice(0, 0, T)) * to_metres, motion.fps);
}

AnimateResult animate(const AnimateOptions& o) {
  check_options(o);
  const fs::path dir = o.output;
  ensure_directory(dir, kStage);
  StageManifest manifest(dir);
  if (!o.from.empty()) manifest.invalidate_from(animate_stages(), o.from);
  AnimateResult result;
  auto run_stage = [&](const std::string& name, const std::string& digest, const std::vector<std::string>& outputs,
                       const std::function<std::string()>& body, const std::function<void()>& load) {
    if (manifest.is_done(name, digest, outputs)) {
      spdlog::info("[{}] unchanged since the last run: skipped", name);
      if (load) load();
      result.stages.push_back({name, "skipped", 0.0});
      return;
    }
    spdlog::info("[{}] running", name);
    const auto start = std::chrono::steady_clock::now();
    const std::string status = body();
    const double seconds = seconds_since(start);
    manifest.mark_done(name, digest, outputs, seconds);
    result.stages.push_back({name, status, seconds});
    spdlog::info("[{}] done in {:.1f} s", name, seconds);
  };

  // prepare
  const InputMesh input = load_input_mesh(o.mesh, o.up);
  const std::string mesh_digest = Digest().add_file(o.mesh).add(geometry::up_axis_name(o.up)).hex();
  const std::string prompt = generate::full_prompt(o.prompt);
  View view;
  if (!o.camera.empty()) {
    view = read_view(o.camera);
  } else {
    render::CameraSettings settings;
    settings.width = o.width;
    settings.height = o.height;
    view.camera = render::make_camera(input.normalized.vertices, settings);
  }
  view.normalization = input.normalization;
  const std::string prepare_digest =
      Digest().add(mesh_digest).add(static_cast<int64_t>(o.width)).add(static_cast<int64_t>(o.height)).add_file(o.camera).add(prompt).hex();
  run_stage("prepare", prepare_digest, {"first_frame.png", "prompt.txt", "camera.json", "mesh_info.json"}, [&] {
    io::write_image(dir / "first_frame.png", render::render_shaded(input.normalized.vertices, input.normalized.faces, view.camera));
    write_file_atomic(dir / "prompt.txt", prompt + "\n", kStage);
    write_view(dir / "camera.json", view);
    write_file_atomic(dir / "mesh_info.json", describe_input_mesh(input).dump(2) + "\n", kStage);
    return std::string("ran");
  }, {});

  // registration
  const body::BodyModel model(body::load_body_model(o.model));
  std::unique_ptr<body::PosePrior> prior;
  if (!o.prior.empty()) prior = std::make_unique<body::PosePrior>(body::load_pose_prior(o.prior));
  std::unique_ptr<vision::BlazePose> pose, video_pose;  // registration's (full, as atu register), the video's
  auto blazepose = [&]() -> vision::BlazePose& {
    if (!pose) pose = std::make_unique<vision::BlazePose>();
    return *pose;
  };
  auto video_blazepose = [&]() -> vision::BlazePose& {
    if (o.tracking.landmark_model == vision::BlazePoseOptions{}.model && !o.tracking.landmark_mirror) {
      return blazepose();  // the same model read the same way: one instance
    }
    vision::BlazePoseOptions options;
    options.model = o.tracking.landmark_model;
    options.mirror_average = o.tracking.landmark_mirror;
    if (!video_pose) video_pose = std::make_unique<vision::BlazePose>(options);
    return *video_pose;
  };
  const fit::RegistrationOptions& ro = o.registration.registration;
  const std::string registration_digest =
      Digest().add(mesh_digest).add(o.model).add_file(o.prior).add(static_cast<int64_t>(o.registration.views.views))
          .add(static_cast<int64_t>(ro.seed)).add(static_cast<int64_t>(ro.global_iterations))
          .add(static_cast<int64_t>(ro.pose_iterations)).add(static_cast<int64_t>(ro.surface_iterations)).hex();
  const fs::path registration_dir = dir / "registration";
  run_stage("registration", registration_digest,
            {"registration/registration.json", "registration/registration.npz", "registration/binding.npz"}, [&] {
              const RegisteredMesh registered = register_input_mesh(input, model, blazepose(), prior.get(), o.registration);
              write_registration(registration_dir, input, model, registered);
              return std::string("ran");
            }, {});
  const LoadedRegistration registration = load_registration(registration_dir, model);

  // video
  const fs::path video_dir = dir / "video", video_path = video_dir / "video.mp4", gt_path = video_dir / "gt.npz";
  Digest video_digest;
  video_digest.add(prepare_digest).add(o.backend).add(static_cast<int64_t>(o.seed)).add(o.fps).add(o.duration_s)
      .add(static_cast<int64_t>(o.max_frames));
  if (o.backend == "video") video_digest.add_file(o.video);
  if (o.backend == "command") video_digest.add(o.command);
  if (o.backend == "mocap") video_digest.add(registration_digest).add(o.motion).add(o.prompt);
  std::vector<std::string> video_outputs = {"video/video.mp4", "video/generation.json"};
  if (o.backend == "mocap") video_outputs.push_back("video/gt.npz");
  run_stage("video", video_digest.hex(), video_outputs, [&] {
    ensure_directory(video_dir, kStage);
    generate::GenerationRequest request;
    request.conditioning = io::read_image(dir / "first_frame.png");
    request.prompt = prompt;
    request.num_frames = static_cast<int>(std::lround(o.duration_s * o.fps));
    request.fps = o.fps;
    request.seed = o.seed;
    request.work_dir = video_dir;
    generate::GenerationResult generated;
    if (o.backend == "video") {
      request.num_frames = o.max_frames;
      generated = generate::VideoFileGenerator(o.video).generate(request, video_path);
    } else if (o.backend == "command") {
      generated = generate::CommandGenerator({o.command, o.command_timeout_s}).generate(request, video_path);
    } else {
      double start_s = 0;
      std::string reason;
      const fs::path bvh = clip_path(o, &start_s, &reason);
      spdlog::info("mocap backend (a stand-in for a video model): {}", reason);
      body::BodyMotion clip = body::retarget_bvh(io::read_bvh(bvh), model.data(), {o.fps, start_s, o.duration_s});
      if (clip.num_frames() > request.num_frames) clip = clip.slice(0, request.num_frames);
      clip.betas = registration.registration.betas.to(torch::kFloat32).view({-1});
      generate::MocapReferenceOptions ref_options;
      generate::MocapStart start;
      start.pose = registration.registration.pose.to(torch::kFloat32);
      start.normalization.scale = static_cast<float>(registration.registration.scale);
      const torch::Tensor R = registration.registration.global_rotation.to(torch::kFloat32).contiguous();
      const torch::Tensor T = registration.registration.translation.to(torch::kFloat32).contiguous();
      for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) start.normalization.rotation(r, c) = R[r][c].item<float>();
        start.normalization.offset[r] = T[r].item<float>();
      }
      start.camera = view.camera;
      ref_options.start = start;
      generate::MocapReference reference = generate::plan_mocap_reference(model, clip, ref_options);
      const fit::Binding& binding = registration.binding;
      const MatX3i& body_faces = model.data().faces;
      reference.surface = [&binding, &body_faces](const MatX3f& body_vertices) {
        return fit::apply_binding(binding, body_vertices, body_faces);
      };
      reference.surface_faces = input.normalized.faces;
      generate::MocapGenerator generator(model, reference, gt_path);
      generated = generator.generate(request, video_path);
      generated.provenance["clip"] = reason;
    }
    generated.provenance["first_frame_difference"] = generated.first_frame_difference;
    generated.provenance["frames"] = generated.frames;
    generated.provenance["fps"] = generated.fps;
    generated.provenance["size"] = {generated.width, generated.height};
    write_file_atomic(video_dir / "generation.json", generated.provenance.dump(2) + "\n", kStage);
    return std::string("ran");
  }, {});

  // tracking
  const fs::path tracking_dir = dir / "tracking";
  const std::string tracking_digest = Digest().add(registration_digest).add(video_digest.hex()).add(tracker_settings(o.tracking))
                                          .add_file(o.prior).add(static_cast<int64_t>(o.max_frames)).hex();
  run_stage("tracking", tracking_digest, {"tracking/tracking.npz", "tracking/tracking.json", "tracking/view.json"}, [&] {
    ensure_directory(tracking_dir, kStage);
    // A checkpoint of other inputs must not be resumed from.
    const fs::path checkpoint = tracking_dir / "checkpoint.pt", key = tracking_dir / "checkpoint.digest";
    // --from tracking (or earlier) asks for a fresh fit, not the old run's last checkpoint.
    const auto& order = animate_stages();
    const bool fresh = !o.from.empty() && std::find(order.begin(), order.end(), o.from) <=
                                              std::find(order.begin(), order.end(), std::string("tracking"));
    const bool resumable =
        !fresh && fs::exists(checkpoint) && fs::exists(key) && read_file(key, kStage) == tracking_digest;
    if (!resumable) {
      std::error_code ec;
      fs::remove(checkpoint, ec);
      write_file_atomic(key, tracking_digest, kStage);
    }
    const io::Video video = io::read_video(video_path, o.max_frames > 0 ? o.max_frames : -1);
    TrackingStageOptions options = o.tracking;
    options.camera = view.camera;
    options.tracker.checkpoint = checkpoint;
    options.tracker.resume = resumable;
    const TrackedVideo tracked =
        track_video(input, model, registration, video.frames, video.fps, video_blazepose(), prior.get(), options);
    if (tracked.result.interrupted) {
      fail(ErrorCode::kNoResult, "tracking", checkpoint.string(), "stopped after {} iterations (run again to resume)",
           tracked.result.iterations);
    }
    write_tracking(tracking_dir, input, model, tracked, false);
    std::fprintf(stderr, "%s", tracked.result.timings.report().c_str());
    return std::string(tracked.result.resumed_at >= 0 ? fmt::format("resumed at {}", tracked.result.resumed_at) : "ran");
  }, {});

  // export
  const std::string export_digest =
      Digest().add(tracking_digest).add(fmt::format("{} {} {}", o.exports.skinned, o.exports.preview, o.exports.frames)).hex();
  std::vector<std::string> export_outputs = {"animation.glb", "motion.npz", "motion.bvh", "export.json"};
  if (o.exports.skinned) export_outputs.push_back("animation_skinned.glb");
  if (o.exports.preview) export_outputs.push_back("preview.mp4");
  const bool has_gt = fs::exists(gt_path) && o.backend == "mocap";
  if (has_gt) export_outputs.push_back("evaluation.json");
  nlohmann::json evaluation;
  run_stage("export", export_digest, export_outputs, [&] {
    const TrackedMotion motion = load_tracked_motion(tracking_dir);
    nlohmann::json report = export_animation(dir, input, model, registration.binding, motion, video_path, o.exports);
    if (has_gt) {
      const eval::MotionErrors e = evaluate_against_ground_truth(model, motion, gt_path);
      evaluation = {{"mpjpe_m", e.mpjpe}, {"pa_mpjpe_m", e.pa_mpjpe}, {"pve_m", e.pve}, {"accel_m_per_s2", e.accel},
                    {"accel_mm_per_frame2", e.accel_mm_per_frame2}, {"frames", motion.frames()},
                    {"ground_truth", gt_path.string()},
                    {"note", "tracked body vs the mocap backend's body, pelvis-aligned, metres (eval/tracking_metrics.h)"}};
      write_file_atomic(dir / "evaluation.json", evaluation.dump(2) + "\n", kStage);
    }
    write_file_atomic(dir / "export.json", report.dump(2) + "\n", kStage);
    return std::string("ran");
  }, [&] {
    if (has_gt) evaluation = nlohmann::json::parse(read_file(dir / "evaluation.json", kStage));
  });
  if (has_gt) {
    eval::MotionErrors e;
    e.mpjpe = evaluation["mpjpe_m"];
    e.pa_mpjpe = evaluation["pa_mpjpe_m"];
    e.pve = evaluation["pve_m"];
    e.accel = evaluation["accel_m_per_s2"];
    e.accel_mm_per_frame2 = evaluation["accel_mm_per_frame2"];
    result.errors = e;
  }

  nlohmann::json stages = nlohmann::json::array();
  for (const StageRun& s : result.stages) stages.push_back({{"stage", s.name}, {"status", s.status}, {"seconds", s.seconds}});
  nlohmann::json outputs = nlohmann::json::object();
  for (const char* f : {"first_frame.png", "prompt.txt", "camera.json", "video/video.mp4", "registration/overlay.png",
                               "tracking/tracking.npz", "animation.glb", "animation_skinned.glb", "motion.npz", "motion.bvh",
                               "preview.mp4", "frames", "evaluation.json"}) {
    if (fs::exists(dir / f)) outputs[f] = fs::absolute(dir / f).string();
  }
  result.summary = {{"mesh", fs::absolute(o.mesh).string()}, {"prompt", o.prompt}, {"backend", o.backend},
                    {"model", o.model}, {"stages", stages}, {"outputs", outputs}};
  if (has_gt) result.summary["evaluation"] = evaluation;
  write_file_atomic(dir / "summary.json", result.summary.dump(2) + "\n", kStage);
  return result;
}

}  // namespace atu::pipeline
