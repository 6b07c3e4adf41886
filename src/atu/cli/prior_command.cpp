// `atu prior train|eval`: the open VPoser-style pose prior, trained on mocap retargeted to a
// body model, and its honest evaluation on held-out frames.
#include <nlohmann/json.hpp>

#include "atu/body/model_spec.h"
#include "atu/body/pose_prior.h"
#include "atu/cli/command.h"
#include "atu/core/error.h"
#include "atu/core/log.h"
#include "atu/core/machine.h"
#include "atu/core/parallel.h"
#include "atu/eval/tracking_benchmark.h"
#include "atu/io/bvh.h"

namespace atu::cli {
namespace {

// The clips a fresh machine has: Debian's assimp-testmodels.
std::vector<std::filesystem::path> default_clips() {
  const std::filesystem::path dir = "/usr/share/assimp/models/BVH";
  std::vector<std::filesystem::path> clips;
  for (const char* name : {"01_01.bvh", "01_03.bvh", "Boxing_Toes.bvh"}) {
    if (std::filesystem::exists(dir / name)) clips.push_back(dir / name);
  }
  if (clips.empty()) {
    fail(ErrorCode::kNotFound, "prior", dir.string(), "no BVH clips (install assimp-testmodels, or pass --bvh)");
  }
  return clips;
}

nlohmann::json evaluation_json(const body::PriorEvaluation& e) {
  return {{"frames", e.frames},
          {"reconstruction_error_deg", e.reconstruction_error_deg},
          {"reconstruction_p90_deg", e.reconstruction_p90_deg},
          {"real_latent_norm", e.real_latent_norm},
          {"random_latent_norm", e.random_latent_norm},
          {"random_below_real_median", e.random_closer_fraction}};
}

void print_evaluation(const char* what, const body::PriorEvaluation& e) {
  spdlog::info("{}: {} poses, reconstruction {:.2f} deg per joint (90th percentile {:.2f}); latent norm real {:.2f} "
               "vs random rotations {:.2f} ({:.1f}% of random poses below the real median)",
               what, e.frames, e.reconstruction_error_deg, e.reconstruction_p90_deg, e.real_latent_norm,
               e.random_latent_norm, 100.0 * e.random_closer_fraction);
}

}  // namespace

std::string resolve_prior_option(const std::string& option, const std::string& model_spec) {
  if (option == "none") return "";
  if (!option.empty()) return option;
  const std::filesystem::path installed = body::installed_pose_prior(model_spec);
  if (installed.empty()) {
    spdlog::info("pose prior: none (setup.sh installs one for the default body; --prior P gives one)");
    return "";
  }
  spdlog::info("pose prior: {} (installed by setup.sh; --prior none runs without)", installed.string());
  return installed.string();
}

std::unique_ptr<body::PosePrior> load_prior_option(const std::string& option, const std::string& model_spec) {
  const std::string path = resolve_prior_option(option, model_spec);
  if (path.empty()) return nullptr;
  return std::make_unique<body::PosePrior>(body::load_pose_prior(path));
}

void add_prior_commands(CLI::App& app, Commands& commands) {
  CLI::App* prior = app.add_subcommand("prior", "The open pose prior (a VPoser-style VAE): train, evaluate");
  prior->require_subcommand(1);

  struct TrainCli {
    std::string model = "default", output, json, hold_out;
    std::vector<std::string> bvh;
    double fps = 30.0;
    body::PriorTrainingOptions training;
  };
  auto t = std::make_shared<TrainCli>();
  CLI::App* train = prior->add_subcommand(
      "train", "Train the prior on BVH mocap retargeted to a body model; prints the data used and the held-out evaluation");
  train->add_option("--model", t->model, "Body model spec")->capture_default_str();
  train->add_option("--bvh", t->bvh, "BVH clips (default: Debian's assimp-testmodels 01_01, 01_03, Boxing_Toes)");
  train->add_option("--hold-out", t->hold_out,
                    "Keep the tracking benchmark's test windows out of training: 'benchmark' (the built-in "
                    "definition) or a --sequences file of `atu bench tracking`");
  train->add_option("--fps", t->fps, "Rate the clips are sampled at")->capture_default_str();
  train->add_option("--steps", t->training.steps, "Optimiser steps")->check(CLI::Range(1, 1000000))->capture_default_str();
  train->add_option("--batch", t->training.batch, "Poses per step")->check(CLI::Range(2, 65536))->capture_default_str();
  train->add_option("--neurons", t->training.neurons, "Hidden layer width")->check(CLI::Range(8, 4096))->capture_default_str();
  train->add_option("--seed", t->training.seed, "Random seed (initialisation, batches, noise)")->capture_default_str();
  train->add_option("-o,--output", t->output, "Output prior (.npz, VPoser v2 key layout)")->required();
  train->add_option("--json", t->json, "Also write the data summary and evaluation as JSON");
  commands.push_back({train, [t] {
    const body::BodyModelData model = body::load_body_model(t->model);
    std::vector<std::filesystem::path> clips(t->bvh.begin(), t->bvh.end());
    if (clips.empty()) clips = default_clips();
    body::PoseDatasetOptions data_options;
    data_options.fps = t->fps;
    if (!t->hold_out.empty()) {
      data_options.excluded =
          eval::sequence_windows(eval::load_tracking_sequences(t->hold_out == "benchmark" ? "" : t->hold_out));
      for (const body::ClipWindow& w : data_options.excluded) {
        spdlog::info("data: {} from {:.2f} to {:.2f} s held out (a benchmark sequence)", w.clip, w.start_s, w.end_s);
      }
    }
    const body::PoseDataset data = body::make_pose_dataset(model, clips, data_options);
    nlohmann::json clip_json = nlohmann::json::array();
    for (size_t i = 0; i < data.clips.size(); ++i) {
      const auto& c = data.clips[i];
      spdlog::info("data: {} ({}): {} frames at {} fps, first {} for training ({} of them in held-out windows), last {} held out",
                   c.name, clips[i].string(), c.frames, t->fps, c.training_frames, c.excluded_frames,
                   c.frames - c.training_frames);
      clip_json.push_back({{"name", c.name}, {"path", clips[i].string()}, {"frames", c.frames},
                           {"training_frames", c.training_frames}, {"excluded_frames", c.excluded_frames}});
    }
    spdlog::info("data: {} training poses (with mirrored copies), {} held out, {} joints of {}; seed {}",
                 data.training.size(0), data.heldout.size(0), data.joint_names.size(), model.name, t->training.seed);
    body::PosePrior p = body::train_pose_prior(data, t->training);
    const body::PriorEvaluation train_eval = body::evaluate_pose_prior(p, data.training);
    const body::PriorEvaluation heldout = body::evaluate_pose_prior(p, data.heldout);
    print_evaluation("training poses", train_eval);
    print_evaluation("held-out poses", heldout);
    p.metadata["model"] = model.name;
    p.metadata["training_frames"] = body::format_training_frames(data);
    p.metadata["fps"] = std::to_string(t->fps);
    if (!data_options.excluded.empty()) p.metadata["excluded_windows"] = body::format_clip_windows(data_options.excluded);
    p.metadata["seed"] = std::to_string(t->training.seed);
    p.metadata["steps"] = std::to_string(t->training.steps);
    // A threaded training sums in another order, so the same data and seed give another prior.
    p.metadata["threads"] = std::to_string(num_threads());
    // So does another CPU's BLAS (core/machine.h).
    p.metadata["machine"] = to_string(describe_machine());
    p.metadata["heldout_error_deg"] = fmt::format("{:.3f}", heldout.reconstruction_error_deg);
    body::save_pose_prior(t->output, p);
    spdlog::info("wrote {}", t->output);
    if (!t->json.empty()) {
      emit_json(nlohmann::json{{"model", model.name}, {"clips", clip_json}, {"seed", t->training.seed},
                               {"steps", t->training.steps}, {"threads", num_threads()}, {"machine", machine_json()},
                               {"training", evaluation_json(train_eval)},
                               {"heldout", evaluation_json(heldout)}}
                    .dump(2),
                t->json);
    }
  }});

  struct EvalCli {
    std::string prior, model = "default", json;
    std::vector<std::string> bvh;
  };
  auto e = std::make_shared<EvalCli>();
  CLI::App* eval = prior->add_subcommand(
      "eval", "Evaluate a prior on held-out mocap frames: reconstruction error and latent norm of real vs random poses");
  eval->add_option("prior", e->prior, "Prior .npz (atu prior train, or converted VPoser v2)")->required();
  eval->add_option("--model", e->model, "Body model the clips are retargeted to")->capture_default_str();
  eval->add_option("--bvh", e->bvh, "BVH clips (default: the Debian clips); frames the prior trained on are skipped");
  eval->add_option("--json", e->json, "Write the evaluation as JSON here (else stdout)");
  commands.push_back({eval, [e] {
    const body::PosePrior p = body::load_pose_prior(e->prior);
    const body::BodyModelData model = body::load_body_model(e->model);
    const std::map<std::string, int> trained = body::training_frames_of(p);
    std::vector<std::filesystem::path> clips(e->bvh.begin(), e->bvh.end());
    if (clips.empty()) clips = default_clips();
    body::PoseDatasetOptions options;
    if (p.metadata.count("fps")) options.fps = std::stod(p.metadata.at("fps"));
    options.mirror = false;
    options.training_frames_of = &trained;
    // The windows training kept out are held out here too.
    if (p.metadata.count("excluded_windows")) options.excluded = body::parse_clip_windows(p.metadata.at("excluded_windows"));
    const body::PoseDataset data = body::make_pose_dataset(model, clips, options);
    if (data.joint_names != p.joint_names()) {
      // A prior for another joint set (VPoser covers SMPL's 21 body joints, not the hands).
      fail(ErrorCode::kUnsupported, "prior eval", e->prior, "the prior's joints differ from model {}'s non-root joints",
           model.name);
    }
    const body::PriorEvaluation r = body::evaluate_pose_prior(p, data.heldout);
    print_evaluation("held-out poses", r);
    nlohmann::json out = evaluation_json(r);
    out["prior"] = e->prior;
    out["model"] = model.name;
    emit_json(out.dump(2), e->json);
  }});
}

}  // namespace atu::cli
