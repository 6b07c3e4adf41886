// `atu motion retarget|info|export-bvh`: BVH motion capture onto body models, and back.
#include <nlohmann/json.hpp>

#include "atu/body/body_model.h"
#include "atu/body/body_motion.h"
#include "atu/body/model_spec.h"
#include "atu/body/retarget.h"
#include "atu/cli/command.h"
#include "atu/core/log.h"
#include "atu/io/bvh.h"

namespace atu::cli {

void add_motion_commands(CLI::App& app, Commands& commands) {
  CLI::App* motion = app.add_subcommand("motion", "Motion capture: retarget BVH onto a body model, inspect, export");
  motion->require_subcommand(1);

  struct RetargetCli {
    std::string bvh, model = "default", output, report;
    double fps = 30.0, start = 0.0, duration = -1.0;
  };
  auto r = std::make_shared<RetargetCli>();
  CLI::App* ret = motion->add_subcommand(
      "retarget", "Retarget a BVH onto a body model; writes motion.npz (pose, global_rotation, translation, smpl_joints, fps)");
  ret->add_option("bvh", r->bvh, "BVH file (CMU, MotionBuilder, 3ds Max, Mixamo or SMPL joint names)")->required();
  ret->add_option("--model", r->model, "Body model: default, makehuman[:DIR], smpl:FILE.npz")->capture_default_str();
  ret->add_option("--fps", r->fps, "Output frame rate (0: the BVH's)")->capture_default_str();
  ret->add_option("--start", r->start, "First frame time, seconds")->capture_default_str();
  ret->add_option("--duration", r->duration, "Seconds to keep (default: to the end)");
  ret->add_option("-o,--output", r->output, "Output motion .npz")->required();
  ret->add_option("--report", r->report, "Write the joint mapping and scale as JSON here");
  commands.push_back({ret, [r] {
    const io::BvhMotion bvh = io::read_bvh(r->bvh);
    const body::BodyModel model(body::load_body_model(r->model));
    body::RetargetReport report;
    const body::BodyMotion m = body::retarget_bvh(bvh, model.data(), {r->fps, r->start, r->duration}, &report);
    body::save_motion_npz(r->output, m, model);
    spdlog::info("retargeted {} ({} frames at {:.1f} fps, {} joints) onto {}: {} frames at {:.1f} fps, {} of {} joints "
                 "mapped, {:.4f} m per BVH unit, up {}",
                 r->bvh, bvh.num_frames(), bvh.fps(), bvh.num_joints(), model.data().name, m.num_frames(), m.fps,
                 report.mapping.size(), model.num_joints(), report.metres_per_unit, report.bvh_up);
    if (!r->report.empty()) {
      nlohmann::json mapping = nlohmann::json::object();
      for (const auto& [model_joint, bvh_joint] : report.mapping) mapping[model_joint] = bvh_joint;
      emit_json(nlohmann::json{{"bvh", r->bvh},
                               {"model", model.data().name},
                               {"frames", m.num_frames()},
                               {"fps", m.fps},
                               {"mapping", mapping},
                               {"unmapped_model_joints", report.unmapped_model_joints},
                               {"metres_per_unit", report.metres_per_unit},
                               {"bvh_up", report.bvh_up}}
                    .dump(2),
                r->report);
    }
  }});

  struct InfoCli {
    std::string input, json;
  };
  auto i = std::make_shared<InfoCli>();
  CLI::App* info = motion->add_subcommand("info", "Print JSON about a BVH or a motion .npz: frames, fps, joints");
  info->add_option("input", i->input, "BVH or motion .npz")->required();
  info->add_option("--json", i->json, "Write the JSON here instead of stdout");
  commands.push_back({info, [i] {
    nlohmann::json out;
    if (std::filesystem::path(i->input).extension() == ".npz") {
      const body::BodyMotion m = body::load_motion_npz(i->input);
      out = {{"frames", m.num_frames()}, {"fps", m.fps}, {"joints", m.joint_names}, {"model", m.model}, {"source", m.source}};
    } else {
      const io::BvhMotion bvh = io::read_bvh(i->input);
      std::vector<std::string> names;
      for (const io::BvhJoint& j : bvh.joints) names.push_back(j.name);
      out = {{"frames", bvh.num_frames()}, {"fps", bvh.fps()}, {"frame_time", bvh.frame_time},
             {"duration_s", bvh.num_frames() * bvh.frame_time}, {"channels", bvh.num_channels()}, {"joints", names}};
    }
    emit_json(out.dump(2), i->json);
  }});

  struct ExportCli {
    std::string input, model = "default", output;
  };
  auto e = std::make_shared<ExportCli>();
  CLI::App* exp = motion->add_subcommand("export-bvh", "Write a motion .npz as BVH on the model's skeleton (cm, ZYX)");
  exp->add_option("input", e->input, "Motion .npz")->required();
  exp->add_option("--model", e->model, "The body model the motion is for")->capture_default_str();
  exp->add_option("-o,--output", e->output, "Output .bvh")->required();
  commands.push_back({exp, [e] {
    const body::BodyMotion m = body::load_motion_npz(e->input);
    const body::BodyModelData model = body::load_body_model(e->model);
    io::write_bvh(e->output, body::motion_to_bvh(m, model));
    spdlog::info("wrote {} ({} frames)", e->output, m.num_frames());
  }});
}

}  // namespace atu::cli
