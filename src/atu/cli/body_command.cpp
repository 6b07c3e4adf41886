#include <sstream>

#include <nlohmann/json.hpp>

#include "atu/body/body_model.h"
#include "atu/body/joint_names.h"
#include "atu/body/makehuman.h"
#include "atu/body/model_spec.h"
#include "atu/body/pose_presets.h"
#include "atu/cli/command.h"
#include "atu/core/error.h"
#include "atu/core/log.h"
#include "atu/geometry/triangle_mesh.h"
#include "atu/io/mesh_export.h"

namespace atu::cli {
namespace {

std::vector<float> parse_betas(const std::string& text, int count) {
  std::vector<float> betas(static_cast<size_t>(count), 0.0f);
  if (text.empty()) return betas;
  std::stringstream ss(text);
  std::string item;
  int i = 0;
  while (std::getline(ss, item, ',')) {
    if (i >= count) fail(ErrorCode::kBadValue, "options", "", "--beta has more than the model's {} values", count);
    try {
      betas[i++] = std::stof(item);
    } catch (const std::exception&) {
      fail(ErrorCode::kBadValue, "options", "", "--beta value '{}' is not a number", item);
    }
  }
  return betas;
}

}  // namespace

void add_body_commands(CLI::App& app, Commands& commands) {
  CLI::App* body = app.add_subcommand("body", "Body models: export, inspect, compile MakeHuman assets");
  body->require_subcommand(1);
  const std::string spec_help = "Body model: default, makehuman[:DIR|FILE.npz], smpl:FILE.npz, or a body .npz";

  struct ExportOptions {
    std::string model = "default", betas, pose = "rest", output;
  };
  auto e = std::make_shared<ExportOptions>();
  CLI::App* exp = body->add_subcommand("export", "Write the body model's mesh for a shape and a pose (metres, +Y up, facing +Z)");
  exp->add_option("--model", e->model, spec_help)->capture_default_str();
  exp->add_option("--beta", e->betas, "Shape coefficients, comma separated (missing ones are 0)");
  exp->add_option("--pose", e->pose, "rest, tpose, apose or bent")->capture_default_str();
  exp->add_option("-o,--output", e->output, "Output mesh (.ply or .obj)")->required();
  commands.push_back({exp, [e] {
    const body::BodyModel model(body::load_body_model(e->model));
    const std::vector<float> betas = parse_betas(e->betas, model.num_shapes());
    const MatX3f pose = body::preset_pose(model.data(), e->pose);
    const torch::Tensor beta_t = torch::from_blob(const_cast<float*>(betas.data()), {1, model.num_shapes()}).clone();
    const torch::Tensor pose_t = torch::from_blob(const_cast<float*>(pose.data()), {1, model.num_joints(), 3}).clone();
    const torch::Tensor v = model.forward(beta_t, pose_t).vertices[0].contiguous();
    const MatX3f vertices = Eigen::Map<const MatX3f>(v.data_ptr<float>(), model.num_vertices(), 3);
    io::write_mesh(e->output, vertices, model.data().faces);
    spdlog::info("wrote {} ({} {}, {} vertices)", e->output, model.data().name, e->pose, model.num_vertices());
  }});

  struct InfoOptions {
    std::string model = "default", json;
  };
  auto i = std::make_shared<InfoOptions>();
  CLI::App* info = body->add_subcommand("info", "Print JSON: counts, joint names, shape dimensions, source, licence");
  info->add_option("--model", i->model, spec_help)->capture_default_str();
  info->add_option("--json", i->json, "Write the JSON to this file instead of stdout");
  commands.push_back({info, [i] {
    const body::BodyModelData m = body::load_body_model(i->model);
    const Eigen::AlignedBox3f box = geometry::bounding_box(m.template_vertices);
    nlohmann::json smpl_map = nlohmann::json::object();
    for (int k = 0; k < m.smpl_joints.size(); ++k) {
      Eigen::Index j;
      m.smpl_joints.from_joints.row(k).maxCoeff(&j);
      smpl_map[m.smpl_joints.names[k]] = m.smpl_joints.valid[k] ? nlohmann::json(m.joint_names[j]) : nlohmann::json();
    }
    const nlohmann::json out = {
        {"name", m.name},
        {"source", m.source},
        {"licence", m.licence},
        {"vertices", m.num_vertices()},
        {"faces", m.faces.rows()},
        {"joints", m.num_joints()},
        {"joint_names", m.joint_names},
        {"parents", m.parents},
        {"shape_dimensions", m.num_shapes()},
        {"shape_names", m.shape_names},
        {"pose_correctives", m.pose_correctives.size() > 0},
        {"rest_pose", m.rest_pose},
        {"height_m", box.sizes().y()},
        {"smpl_joint_map", smpl_map},
        {"blazepose_landmarks_mapped", std::count(m.blazepose.valid.begin(), m.blazepose.valid.end(), 1)},
    };
    emit_json(out.dump(2), i->json);
  }});

  struct ImportOptions {
    std::string assets, output;
    body::MakeHumanOptions options;
  };
  auto im = std::make_shared<ImportOptions>();
  CLI::App* imp = body->add_subcommand(
      "import-makehuman", "Compile the CC0 MakeHuman assets into a body model .npz (once; later loads read the file)");
  imp->add_option("assets", im->assets, "MakeHuman / MPFB2 asset folder (3dobjs, mesh_metadata, rigs, targets)")->required();
  imp->add_option("-o,--output", im->output, "Output .npz (default: the data dir, where `--model makehuman` looks)");
  imp->add_option("--samples", im->options.samples, "Macro-model samples for the PCA")->capture_default_str();
  imp->add_option("--components", im->options.components, "Shape directions kept (10-16)")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  imp->add_option("--seed", im->options.seed, "Random seed of the samples")->capture_default_str();
  imp->add_option("--weight-smoothing", im->options.weight_smoothing, "Diffusion iterations on the rig's skinning weights")
      ->capture_default_str();
  commands.push_back({imp, [im] {
    body::MakeHumanReport report;
    const body::BodyModelData m = body::import_makehuman(im->assets, im->options, &report);
    const std::string output = im->output.empty() ? body::default_makehuman_model_path().string() : im->output;
    body::save_body_npz(output, m);
    spdlog::info("wrote {}: {} shape components explain {:.2f}% of the macro-model variance; joint regressor error {:.2f} mm",
                 output, m.num_shapes(), 100 * report.explained_variance, 1000 * report.regressor_error_m);
  }});
}

}  // namespace atu::cli
