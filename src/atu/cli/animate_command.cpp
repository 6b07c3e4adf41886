// `atu animate MESH --prompt "..." -o DIR`: the main job, as resumable stages over a work
// directory (pipeline/animate.h); `atu demo`: the same on built-in inputs, offline.
#include <cstdio>

#include "atu/body/default_body.h"
#include "atu/cli/command.h"
#include "atu/core/atomic_file.h"
#include "atu/core/log.h"
#include "atu/io/mesh_export.h"
#include "atu/pipeline/animate.h"

namespace atu::cli {
namespace {

namespace fs = std::filesystem;

// Options shared by animate and demo.
void add_pipeline_options(CLI::App* sub, pipeline::AnimateOptions& o, std::string& up, std::string& prior) {
  sub->add_option("--model", o.model, "Body model spec (default, makehuman[:DIR], smpl:FILE.npz)")->capture_default_str();
  sub->add_option("--prior", prior, "Pose prior .npz (atu prior train or VPoser v2); default: the one setup.sh installs for the default body; none: without (registration and tracking)");
  sub->add_option("--up", up, "Up axis of the mesh file (auto, x, y, z, -y, ...)")->capture_default_str();
  sub->add_option("--camera", o.camera, "View file (atu render --camera-out) for I_0 and tracking");
  sub->add_option("--width", o.width, "Width of I_0 and the generated video")->capture_default_str();
  sub->add_option("--height", o.height, "Height of I_0 and the generated video")->capture_default_str();
  sub->add_option("--work-width", o.tracking.width, "Tracking width")->capture_default_str();
  sub->add_option("--work-height", o.tracking.height, "Tracking height")->capture_default_str();
  sub->add_option("--landmark-model", o.tracking.landmark_model, "BlazePose lite, full or heavy on the video")
      ->capture_default_str();
  add_switch(sub, "landmark-mirror", o.tracking.landmark_mirror,
             "Average BlazePose's reading of each video frame with its reading of the frame mirrored (twice the landmark "
             "model's time)");
  sub->add_option("--views", o.registration.views.views, "Renders of the mesh for registration's landmarks")
      ->check(CLI::Range(4, 64))->capture_default_str();
  sub->add_option("--motion", o.motion, "mocap backend: a built-in clip (walk, jump, boxing) or a .bvh; default: by the prompt's words");
  sub->add_option("--duration", o.duration_s, "Seconds of video to generate")->capture_default_str();
  sub->add_option("--fps", o.fps, "Frame rate of the generated video")->capture_default_str();
  sub->add_option("--video-seed", o.seed, "Seed handed to the video backend ({seed})")->capture_default_str();
  sub->add_option("--max-frames", o.max_frames, "Track only the first frames of the video");
  sub->add_option("--from", o.from, "Re-run from this stage on (prepare, registration, video, tracking, export)");
  sub->add_flag("--frames", o.exports.frames, "Also write frames/frame_NNNN.ply");
  add_off_flag(sub, "skinned", o.exports.skinned, "Do not write animation_skinned.glb");
  add_off_flag(sub, "preview", o.exports.preview, "Do not write preview.mp4");
  sub->add_option("--checkpoint-every", o.tracking.tracker.checkpoint_every, "Tracking iterations between checkpoints")
      ->capture_default_str();
  add_tracker_options(sub, o.tracking.tracker);
  add_observation_options(sub, o.tracking.observations);
}

void print_summary(const pipeline::AnimateResult& r, const fs::path& dir) {
  std::printf("stage          status         seconds\n");
  for (const pipeline::StageRun& s : r.stages) std::printf("%-14s %-14s %7.1f\n", s.name.c_str(), s.status.c_str(), s.seconds);
  std::printf("\noutputs in %s:\n", dir.string().c_str());
  for (const auto& [name, path] : r.summary["outputs"].items()) std::printf("  %-24s %s\n", name.c_str(), path.get<std::string>().c_str());
  if (r.errors) {
    std::printf("\ntracking error against the mocap ground truth (%d frames, metres, pelvis-aligned):\n",
                r.summary["evaluation"]["frames"].get<int>());
    std::printf("  MPJPE %.4f  PA-MPJPE %.4f  PVE %.4f  accel %.2f m/s^2\n", r.errors->mpjpe, r.errors->pa_mpjpe, r.errors->pve,
                r.errors->accel);
  }
}

}  // namespace

void add_animate_command(CLI::App& app, Commands& commands) {
  struct Options {
    pipeline::AnimateOptions animate;
    std::string mesh, up = "auto", prior;
  };
  auto o = std::make_shared<Options>();
  CLI::App* sub = app.add_subcommand(
      "animate", "Animate a humanoid mesh from a text prompt: conditioning render, prompt, video from a backend, "
                 "registration, tracking, export (animation.glb, animation_skinned.glb, motion.npz, motion.bvh, "
                 "preview.mp4). Re-running skips finished stages; an interrupted run resumes.");
  sub->add_option("mesh", o->mesh, "Humanoid mesh (OBJ, PLY, glTF, FBX, Collada, ...)")->required();
  sub->add_option("--prompt", o->animate.prompt, "The action, e.g. \"dancing K-pop\"")->required();
  sub->add_option("-o,--output", o->animate.output, "Work directory")->required();
  sub->add_option("--backend", o->animate.backend, "video (a video you made), command (runs a video model), mocap "
                  "(a motion-capture stand-in, offline)")->capture_default_str();
  sub->add_option("--video", o->animate.video, "backend video: the video file or frame folder, made from first_frame.png");
  sub->add_option("--command", o->animate.command, "backend command: template with {image} {prompt_file} {prompt} {out} "
                  "{frames} {fps} {width} {height} {seed} {work_dir}");
  sub->add_option("--command-timeout", o->animate.command_timeout_s, "backend command: seconds before it is stopped")
      ->capture_default_str();
  add_pipeline_options(sub, o->animate, o->up, o->prior);
  commands.push_back({sub, [o] {
    o->animate.mesh = o->mesh;
    o->animate.up = geometry::parse_up_axis(o->up);
    o->animate.prior = resolve_prior_option(o->prior, o->animate.model);
    const pipeline::AnimateResult r = pipeline::animate(o->animate);
    print_summary(r, o->animate.output);
  }});
}

void add_demo_command(CLI::App& app, Commands& commands) {
  struct Options {
    pipeline::AnimateOptions animate;
    std::string mesh, up = "auto", prior;
  };
  auto o = std::make_shared<Options>();
  o->animate.output = "atu-demo";
  o->animate.prompt = "boxing, throwing punches";
  o->animate.duration_s = 3.0;
  o->animate.width = 384;
  o->animate.height = 640;
  CLI::App* sub = app.add_subcommand(
      "demo", "The main job offline on built-in inputs: the built-in default body (or --mesh) animated by the mocap "
              "backend (a CMU clip from Debian's assimp-testmodels standing in for a video model), through registration, "
              "tracking and export; prints the tracking error against the clip's ground truth");
  sub->add_option("-o,--output", o->animate.output, "Work directory")->capture_default_str();
  sub->add_option("--mesh", o->mesh, "Input mesh (default: the built-in default body)");
  sub->add_option("--prompt", o->animate.prompt, "The action (picks the built-in clip)")->capture_default_str();
  add_pipeline_options(sub, o->animate, o->up, o->prior);
  commands.push_back({sub, [o] {
    const fs::path dir(o->animate.output);
    ensure_directory(dir, "demo");
    fs::path mesh = o->mesh;
    if (mesh.empty()) {
      const body::BodyModelData model = body::default_body();
      mesh = dir / "default_body.ply";
      if (!fs::exists(mesh)) io::write_mesh(mesh, model.template_vertices, model.faces);
    }
    o->animate.mesh = mesh;
    o->animate.up = geometry::parse_up_axis(o->up);
    o->animate.prior = resolve_prior_option(o->prior, o->animate.model);
    o->animate.backend = "mocap";
    const pipeline::AnimateResult r = pipeline::animate(o->animate);
    print_summary(r, dir);
  }});
}

}  // namespace atu::cli
