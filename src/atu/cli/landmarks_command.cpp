#include <filesystem>

#include <nlohmann/json.hpp>

#include "atu/body/joint_names.h"
#include "atu/body/model_spec.h"
#include "atu/body/body_model.h"
#include "atu/body/retarget.h"
#include "atu/eval/registration_benchmark.h"
#include "atu/cli/command.h"
#include "atu/io/bvh.h"
#include "atu/core/error.h"
#include "atu/core/log.h"
#include "atu/core/progress.h"
#include "atu/eval/landmark_benchmark.h"
#include "atu/io/image_io.h"
#include "atu/io/video_io.h"
#include "atu/pipeline/input_mesh.h"
#include "atu/vision/blazepose.h"
#include "atu/vision/landmark_smoother.h"
#include "atu/vision/multiview_landmarks.h"

namespace atu::cli {
namespace {
namespace fs = std::filesystem;

nlohmann::json landmarks_json(const std::array<vision::Landmark, 33>& lm, int width, int height) {
  nlohmann::json out = nlohmann::json::array();
  for (int k = 0; k < 33; ++k) {
    out.push_back({{"name", body::kBlazePoseLandmarkNames[k]},
                   {"x", lm[k].x},
                   {"y", lm[k].y},
                   {"z", lm[k].z},
                   {"x_norm", lm[k].x / width},
                   {"y_norm", lm[k].y / height},
                   {"visibility", lm[k].visibility},
                   {"presence", lm[k].presence}});
  }
  return out;
}

nlohmann::json frame_json(int index, const vision::PoseResult& r, const std::array<vision::Landmark, 33>& smoothed, int w, int h) {
  nlohmann::json f = {{"index", index}, {"found", r.found}, {"pose_flag", r.pose_flag}};
  if (!r.found) return f;
  f["roi"] = {{"cx", r.roi.cx}, {"cy", r.roi.cy}, {"width", r.roi.width}, {"height", r.roi.height}, {"rotation_deg", r.roi.rotation * 180 / M_PI}};
  f["landmarks"] = landmarks_json(r.landmarks, w, h);
  f["smoothed"] = landmarks_json(smoothed, w, h);
  nlohmann::json world = nlohmann::json::array();
  for (const auto& p : r.world) world.push_back({p.x(), p.y(), p.z()});
  f["world_m"] = world;
  return f;
}

constexpr const char* kMirrorHelp =
    "Average each reading with the landmark model's reading of the crop mirrored (twice its time)";

}  // namespace

void add_landmarks_commands(CLI::App& app, Commands& commands) {
  struct Options {
    std::string input, output, overlay, model = "full";
    double fps = 30;
    bool mirror = false;
  };
  auto o = std::make_shared<Options>();
  CLI::App* sub = app.add_subcommand(
      "landmarks", "Detect the 33 BlazePose landmarks in an image, a video or a folder of frames (tracking and One-Euro "
                   "smoothing for video; frames without a person are marked, not dropped)");
  sub->add_option("input", o->input, "Image (.png/.jpg), video (.mp4, .webm, ...) or folder of numbered frames")->required();
  sub->add_option("-o,--output", o->output, "Landmarks JSON")->required();
  sub->add_option("--model", o->model, "Landmark model: lite, full or heavy")->capture_default_str();
  sub->add_option("--overlay", o->overlay, "Also draw the landmarks: .png for an image, .mp4 for a video");
  sub->add_option("--fps", o->fps, "Frame rate assumed for a folder of frames")->capture_default_str();
  add_switch(sub, "mirror", o->mirror, kMirrorHelp);
  commands.push_back({sub, [o] {
    vision::BlazePoseOptions options;
    options.model = o->model;
    options.mirror_average = o->mirror;
    vision::BlazePose pose(options);
    nlohmann::json frames = nlohmann::json::array();
    const fs::path input(o->input);
    int width = 0, height = 0, found = 0;
    double fps = 0;
    if (io::is_image_path(input) && !fs::is_directory(input)) {
      Image image = io::read_image(input);
      width = image.width;
      height = image.height;
      const vision::PoseResult r = pose.detect(image);
      found += r.found;
      frames.push_back(frame_json(0, r, r.landmarks, width, height));
      if (!o->overlay.empty()) {
        if (r.found) vision::draw_pose(image, r.landmarks);
        io::write_image(o->overlay, image);
      }
    } else {
      io::VideoReader reader(input, o->fps);
      width = reader.info().width;
      height = reader.info().height;
      fps = reader.info().fps;
      std::unique_ptr<io::VideoWriter> writer;
      if (!o->overlay.empty()) writer = std::make_unique<io::VideoWriter>(o->overlay, width, height, fps);
      vision::LandmarkSmoother smoother;
      Progress progress("landmarks", std::max<int64_t>(1, reader.info().frame_count));
      Image frame;
      int index = 0;
      while (reader.read(frame)) {
        const vision::PoseResult r = pose.track(frame);
        found += r.found;
        const auto smoothed = smoother.smooth(r, index / fps);
        frames.push_back(frame_json(index, r, smoothed, frame.width, frame.height));
        if (writer) {
          if (r.found) vision::draw_pose(frame, smoothed);
          writer->write(frame);
        }
        ++index;
        progress.advance();
      }
      progress.finish();
      if (index == 0) fail(ErrorCode::kBadFormat, "landmarks", o->input, "no frames");
      if (writer) writer->close();
    }
    const nlohmann::json out = {{"source", o->input}, {"model", o->model}, {"width", width}, {"height", height},
                                {"fps", fps}, {"frames_with_person", found}, {"coordinates", "pixels, pixel i covers [i, i+1); x_norm = x / width"},
                                {"frames", frames}};
    emit_json(out.dump(1), o->output);
    spdlog::info("person found in {} of {} frames", found, frames.size());
  }});

  struct Options3d {
    std::string mesh, output, up = "auto", model = "full";
    int views = 16;
  };
  auto t = std::make_shared<Options3d>();
  CLI::App* tri = app.add_subcommand(
      "landmarks3d", "Render a mesh from cameras around it, detect BlazePose landmarks in every view and triangulate them");
  tri->add_option("mesh", t->mesh, "Mesh file")->required();
  tri->add_option("-o,--output", t->output, "3D landmarks JSON")->required();
  tri->add_option("--views", t->views, "Number of views")->check(CLI::Range(2, 128))->capture_default_str();
  tri->add_option("--up", t->up, "Up axis: auto, x, y, z, +x, -x, ...")->capture_default_str();
  tri->add_option("--model", t->model, "Landmark model: lite, full or heavy")->capture_default_str();
  commands.push_back({tri, [t] {
    const pipeline::InputMesh input = pipeline::load_input_mesh(t->mesh, geometry::parse_up_axis(t->up));
    vision::BlazePoseOptions options;
    options.model = t->model;
    vision::BlazePose pose(options);
    vision::MultiViewOptions mv;
    mv.views = t->views;
    const vision::MultiViewLandmarks r = vision::triangulate_mesh_landmarks(input.normalized.vertices, input.normalized.faces, pose, mv);
    if (r.views_with_person * 2 < t->views) {
      fail(ErrorCode::kNoResult, "landmarks3d", t->mesh, "no humanoid found in {} of {} views", t->views - r.views_with_person,
           t->views);
    }
    auto to_file = [&](const Eigen::Vector3d& p) {
      MatX3f m(1, 3);
      m.row(0) = p.cast<float>().transpose();
      const MatX3f back = input.normalization.invert(m);
      return nlohmann::json::array({back(0, 0), back(0, 1), back(0, 2)});
    };
    nlohmann::json landmarks = nlohmann::json::array(), joints = nlohmann::json::array();
    for (int k = 0; k < 33; ++k) {
      const auto& l = r.landmarks[k];
      landmarks.push_back({{"name", body::kBlazePoseLandmarkNames[k]},
                           {"position", {l.position.x(), l.position.y(), l.position.z()}},
                           {"position_in_file", to_file(l.position)},
                           {"confidence", l.confidence},
                           {"inlier_views", l.inliers},
                           {"reprojection_error_px", l.mean_error_px},
                           {"valid", l.valid}});
    }
    for (int k = 0; k < 24; ++k) {
      const Eigen::Vector3d& p = r.joints.position[k];
      joints.push_back({{"name", body::kSmplJointNames[k]},
                        {"position", {p.x(), p.y(), p.z()}},
                        {"position_in_file", to_file(p)},
                        {"confidence", r.joints.confidence[k]}});
    }
    const nlohmann::json out = {{"mesh", t->mesh},
                                {"views", t->views},
                                {"views_with_person", r.views_with_person},
                                {"frame", "atu normalised frame (unit height, centred, +Y up, facing +Z); position_in_file in the mesh's own"},
                                {"landmarks", landmarks},
                                {"smpl_joints", joints}};
    emit_json(out.dump(1), t->output);
    spdlog::info("person in {} of {} views", r.views_with_person, t->views);
  }});
}

void add_bench_commands(CLI::App& app, Commands& commands) {
  CLI::App* bench = app.add_subcommand("bench", "Measured benchmarks (accuracy against ground truth)");
  bench->require_subcommand(1);
  struct Options {
    std::vector<std::string> models{"default"};
    std::vector<std::string> bvh{"/usr/share/assimp/models/BVH/01_01.bvh", "/usr/share/assimp/models/BVH/01_03.bvh"};
    int clip_frames = 8;
    std::string json, landmark_model = "full";
    bool mirror = false;
  };
  auto o = std::make_shared<Options>();
  CLI::App* lm = bench->add_subcommand(
      "landmarks", "BlazePose on renders of body models: detection rate, 2D joint error against the model's joints, "
                   "3D error of joints triangulated from 16 views; and the detection rate on Debian's human.zae");
  lm->add_option("--model", o->models, "Body models to render (repeatable)")->capture_default_str();
  lm->add_option("--landmark-model", o->landmark_model, "lite, full or heavy")->capture_default_str();
  add_switch(lm, "mirror", o->mirror, kMirrorHelp);
  lm->add_option("--bvh", o->bvh, "Mocap clips whose frames pose the models too (missing files are skipped)")->capture_default_str();
  lm->add_option("--clip-frames", o->clip_frames, "Frames taken from each clip, evenly spaced")->check(CLI::Range(0, 1000))->capture_default_str();
  lm->add_option("--json", o->json, "Also write the results as JSON");
  commands.push_back({lm, [o] {
    vision::BlazePoseOptions options;
    options.model = o->landmark_model;
    options.mirror_average = o->mirror;
    vision::BlazePose pose(options);
    nlohmann::json results = nlohmann::json::array();
    for (const std::string& spec : o->models) {
      const body::BodyModelData model = body::load_body_model(spec);
      eval::LandmarkBenchmarkOptions bench_options;
      for (const std::string& clip : o->bvh) {
        if (!fs::exists(clip) || o->clip_frames == 0) continue;
        const body::BodyMotion motion = body::retarget_bvh(io::read_bvh(clip), model, {30.0, 0.0, -1.0});
        for (int k = 0; k < o->clip_frames; ++k) {
          // Local joint rotations only: the views around the body come from the azimuths.
          const int f = static_cast<int>((k + 0.5) * motion.num_frames() / o->clip_frames);
          const torch::Tensor p = motion.pose[f].contiguous();
          bench_options.extra_poses.push_back(Eigen::Map<const MatX3f>(p.data_ptr<float>(), model.num_joints(), 3));
        }
        spdlog::info("{}: {} frames of {} pose {}", spec, o->clip_frames, clip, model.name);
      }
      const eval::LandmarkBenchmarkResult r = eval::benchmark_landmarks(model, pose, bench_options);
      std::printf("%s\n", r.summary().c_str());
      results.push_back(r.to_json());
    }
    const fs::path zae = "/usr/share/assimp/models/Collada/human.zae";
    if (fs::exists(zae)) {
      const pipeline::InputMesh input = pipeline::load_input_mesh(zae);
      const eval::DetectionRate d = eval::detection_rate(input.normalized.vertices, input.normalized.faces, pose,
                                                          {0, 30, -30, 60, -60, 90, -90, 15, -15, 45}, 512, 768);
      std::printf("human.zae: person found in %d/%d renders\n", d.frames_with_person, d.frames);
      results.push_back({{"model", "human.zae"}, {"frames", d.frames}, {"frames_with_person", d.frames_with_person}});
    }
    if (!o->json.empty()) emit_json(nlohmann::json({{"landmarks", results}}).dump(2), o->json);
  }});
  struct RegisterOptions {
    std::string model = "default", json;
    std::vector<std::string> bvh{"/usr/share/assimp/models/BVH/01_01.bvh", "/usr/share/assimp/models/BVH/01_03.bvh"};
    eval::RegistrationBenchmarkOptions bench;
  };
  auto r = std::make_shared<RegisterOptions>();
  CLI::App* reg = bench->add_subcommand(
      "register", "Registration against ground truth: bodies with random shapes and CMU poses, turned, remeshed and "
                  "noisy, registered from their renders; joint and vertex errors in mm");
  reg->add_option("--model", r->model, "Body model")->capture_default_str();
  reg->add_option("--cases", r->bench.cases, "Number of cases")->check(CLI::Range(1, 1000))->capture_default_str();
  reg->add_option("--seed", r->bench.seed, "Random seed")->capture_default_str();
  reg->add_option("--bvh", r->bvh, "Clips the poses are drawn from")->capture_default_str();
  reg->add_option("--p2p-weight", r->bench.registration.p2p_weight, "Weight of the surface term")->capture_default_str();
  reg->add_option("--surface-iterations", r->bench.registration.surface_iterations, "Iterations of the surface stage")->capture_default_str();
  reg->add_option("--json", r->json, "Also write the results as JSON");
  commands.push_back({reg, [r] {
    for (const std::string& clip : r->bvh) {
      if (fs::exists(clip)) r->bench.clips.push_back(clip);
    }
    const body::BodyModel model(body::load_body_model(r->model));
    vision::BlazePose pose;
    const eval::RegistrationBenchmarkResult result = eval::benchmark_registration(model, pose, r->bench);
    std::printf("%s\n", result.summary().c_str());
    if (!r->json.empty()) {
      nlohmann::json cases = nlohmann::json::array();
      for (const auto& c : result.cases) {
        cases.push_back({{"clip", c.clip}, {"frame", c.clip_frame}, {"yaw_deg", c.yaw_deg}, {"views_with_person", c.views_with_person},
                         {"joint_error_m", c.joint_error_m}, {"vertex_error_m", c.vertex_error_m}, {"binding_error", c.binding_error}});
      }
      emit_json(nlohmann::json{{"model", result.model}, {"cases", cases}, {"mean_joint_error_m", result.mean_joint_error_m},
                               {"mean_vertex_error_m", result.mean_vertex_error_m}}.dump(2),
                r->json);
    }
  }});
}

}  // namespace atu::cli
