// `atu generate`: a video of the input performing a motion, from a video backend. Today the
// `mocap` reference backend (a body model playing a motion-capture clip, with ground truth).
#include <cmath>
#include <cstdio>

#include "atu/body/body_model.h"
#include "atu/body/model_spec.h"
#include "atu/body/retarget.h"
#include "atu/cli/command.h"
#include "atu/core/error.h"
#include "atu/core/log.h"
#include "atu/generate/mocap_reference.h"
#include "atu/generate/prompt.h"
#include "atu/io/bvh.h"
#include "atu/io/image_io.h"
#include "atu/io/mesh_import.h"

namespace atu::cli {
namespace {

float camera_azimuth(const std::string& name) {
  if (name == "front") return 0.0f;
  if (name == "left") return 90.0f;
  if (name == "back") return 180.0f;
  if (name == "right") return -90.0f;
  try {
    size_t used = 0;
    const float a = std::stof(name, &used);
    if (used == name.size() && std::isfinite(a)) return a;
  } catch (const std::exception&) {
  }
  fail(ErrorCode::kBadValue, "options", "", "--camera must be front, left, back, right or an azimuth in degrees, not '{}'",
       name);
}

}  // namespace

void add_generate_command(CLI::App& app, Commands& commands) {
  {
    auto action = std::make_shared<std::string>();
    CLI::App* prompt = app.add_subcommand(
        "prompt", "Print the full prompt for a video model: the action inside the paper's template (what atu animate "
                  "writes to prompt.txt)");
    prompt->add_option("action", *action, "The action, e.g. \"dancing K-pop\"")->required();
    commands.push_back({prompt, [action] { std::printf("%s\n", generate::full_prompt(*action).c_str()); }});
  }

  struct Options {
    std::string backend = "mocap", mesh = "default", motion, output, gt, prompt = "performing the motion",
                camera = "front", conditioning;
    double start = 0.0, duration = 5.0, fps = 30.0;
    generate::MocapReferenceOptions reference;
  };
  auto o = std::make_shared<Options>();
  CLI::App* sub = app.add_subcommand(
      "generate",
      "Make a video of the input performing a motion with a video backend. Backend mocap: a body model plays a BVH "
      "clip (retargeted) or a motion .npz, rendered like the conditioning frame (white background, light grey, fixed "
      "camera; frame 0 is the rest pose), with ground truth in --gt.");
  sub->add_option("--backend", o->backend, "Video backend (mocap)")->capture_default_str();
  sub->add_option("--mesh", o->mesh, "Body model spec (default, makehuman[:DIR], smpl:FILE.npz)")->capture_default_str();
  sub->add_option("--motion", o->motion, "BVH clip or motion .npz (atu motion retarget) for the mocap backend");
  sub->add_option("--prompt", o->prompt, "The action, for backends that use a video model")->capture_default_str();
  sub->add_option("--start", o->start, "Start of the clip, seconds")->capture_default_str();
  sub->add_option("--duration", o->duration, "Seconds of video")->capture_default_str();
  sub->add_option("--fps", o->fps, "Frame rate")->capture_default_str();
  sub->add_option("--width", o->reference.camera.width, "Video width")->capture_default_str();
  sub->add_option("--height", o->reference.camera.height, "Video height")->capture_default_str();
  sub->add_option("--camera", o->camera, "front, left, back, right or an azimuth in degrees")->capture_default_str();
  sub->add_option("--blend-in", o->reference.blend_in_s, "Seconds to blend from the rest pose into the clip")->capture_default_str();
  sub->add_option("--supersample", o->reference.shade.supersample, "Antialiasing samples per axis")->check(CLI::Range(1, 8))->capture_default_str();
  sub->add_option("-o,--output", o->output, "Output video (.mp4, .webm, .avi, .gif)")->required();
  sub->add_option("--gt", o->gt, "Also write the ground truth (.npz: vertices, joints, body parameters, camera)");
  sub->add_option("--conditioning-out", o->conditioning, "Also write the conditioning image I_0 (.png)");
  commands.push_back({sub, [o] {
    if (o->backend != "mocap") {
      fail(ErrorCode::kUnsupported, "generate", "", "unknown backend '{}' (available: mocap)", o->backend);
    }
    if (o->motion.empty()) fail(ErrorCode::kBadValue, "generate", "", "the mocap backend needs --motion (a .bvh or motion .npz)");
    if (!(o->fps > 0 && o->fps <= 240)) fail(ErrorCode::kBadValue, "options", "", "--fps must be in (0, 240]");
    if (!(o->duration > 0)) fail(ErrorCode::kBadValue, "options", "", "--duration must be positive");
    o->reference.camera.azimuth_deg = camera_azimuth(o->camera);
    if (!body::is_body_model_spec(o->mesh)) {
      fail(ErrorCode::kUnsupported, "generate", o->mesh,
           "the mocap backend animates body models (default, makehuman, smpl:FILE.npz); an arbitrary mesh needs "
           "registration, which this version does not have");
    }
    const body::BodyModel model(body::load_body_model(o->mesh));
    body::BodyMotion clip;
    const std::filesystem::path motion_path(o->motion);
    if (motion_path.extension() == ".npz") {
      const body::BodyMotion full = body::load_motion_npz(motion_path);
      if (full.pose.size(1) != model.num_joints()) {
        fail(ErrorCode::kBadValue, "generate", o->motion, "the motion is for {} ({} joints), not {}", full.model,
             full.pose.size(1), model.data().name);
      }
      // Resample by nearest frame is not enough for the ground truth: ask for the file's rate.
      if (std::abs(full.fps - o->fps) > 1e-6) {
        fail(ErrorCode::kBadValue, "generate", o->motion, "the motion is at {} fps; pass --fps {} or retarget again",
             full.fps, full.fps);
      }
      const int begin = static_cast<int>(std::lround(o->start * full.fps));
      if (begin >= full.num_frames()) fail(ErrorCode::kBadValue, "generate", o->motion, "--start is past the end");
      const int end = std::min(full.num_frames(), begin + static_cast<int>(std::lround(o->duration * full.fps)));
      clip = full.slice(begin, end);
    } else {
      clip = body::retarget_bvh(io::read_bvh(motion_path), model.data(), {o->fps, o->start, o->duration});
    }
    const int wanted = static_cast<int>(std::lround(o->duration * o->fps));
    if (clip.num_frames() < wanted) {
      spdlog::warn("{}: the clip has {} frames from {} s, fewer than the {} asked for", o->motion, clip.num_frames(),
                   o->start, wanted);
    } else if (clip.num_frames() > wanted) {
      clip = clip.slice(0, wanted);
    }
    const generate::MocapReference reference = generate::plan_mocap_reference(model, clip, o->reference);
    generate::MocapGenerator generator(model, reference, o->gt);
    generate::GenerationRequest request;
    request.conditioning = generate::render_conditioning(model, reference, o->reference.shade);
    request.prompt = generate::full_prompt(o->prompt);
    request.num_frames = clip.num_frames();
    request.fps = o->fps;
    if (!o->conditioning.empty()) io::write_image(o->conditioning, request.conditioning);
    (void)generator.generate(request, o->output);
    spdlog::info("wrote {} ({} frames, {}x{}, {} fps){}", o->output, clip.num_frames(), reference.camera.width,
                 reference.camera.height, o->fps, o->gt.empty() ? "" : " and " + o->gt);
  }});
}

}  // namespace atu::cli
