#include "atu/body/makehuman.h"

#include <zlib.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <sstream>

#include "atu/body/joint_names.h"
#include "atu/body/joint_regressor.h"
#include "atu/body/point_maps.h"
#include "atu/body/skinning_weights.h"
#include "atu/core/atomic_file.h"
#include "atu/core/error.h"
#include "atu/core/log.h"
#include "atu/core/parallel.h"
#include "atu/core/paths.h"
#include "atu/geometry/edge_topology.h"

namespace atu::body {
namespace fs = std::filesystem;

namespace {

constexpr const char* kStage = "makehuman import";
constexpr int kCacheVersion = 2;
constexpr float kDecimetre = 0.1f;  // MakeHuman's unit

// cmu_mb bone standing in for each SMPL joint.
const std::array<std::string, kSmplJointCount> kCmuForSmpl = {
    "Hips",        "LeftUpLeg",      "RightUpLeg",    "LowerBack", "LeftLeg",      "RightLeg",
    "Spine",       "LeftFoot",       "RightFoot",     "Spine1",    "LeftToeBase",  "RightToeBase",
    "Neck",        "LeftShoulder",   "RightShoulder", "Head",      "LeftArm",      "RightArm",
    "LeftForeArm", "RightForeArm",   "LeftHand",      "RightHand", "LeftFingerBase", "RightFingerBase"};

nlohmann::json read_json(const fs::path& path) {
  const std::string text = read_file(path, kStage);
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    fail(ErrorCode::kBadFormat, kStage, path.string(), "not valid JSON: {}", e.what());
  }
}

std::string read_gzip(const fs::path& path) {
  if (!fs::exists(path)) fail(ErrorCode::kNotFound, kStage, path.string(), "missing MakeHuman target");
  gzFile file = gzopen(path.c_str(), "rb");
  if (!file) fail(ErrorCode::kIo, kStage, path.string(), "cannot open");
  std::string out;
  char buffer[1 << 16];
  int n;
  while ((n = gzread(file, buffer, sizeof(buffer))) > 0) out.append(buffer, static_cast<size_t>(n));
  const bool failed = n < 0;
  gzclose(file);
  if (failed) fail(ErrorCode::kBadFormat, kStage, path.string(), "corrupt gzip data");
  return out;
}

// A target: sparse displacements (decimetres) of base-mesh vertices.
struct Target {
  std::vector<int> index;
  std::vector<Eigen::Vector3f> delta;
};

Target read_target(const fs::path& path, int num_vertices) {
  Target t;
  std::istringstream in(read_gzip(path));
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream words(line);
    int index;
    float x, y, z;
    if (!(words >> index >> x >> y >> z)) fail(ErrorCode::kBadFormat, kStage, path.string(), "bad line '{}'", line);
    if (index < 0 || index >= num_vertices) fail(ErrorCode::kBadFormat, kStage, path.string(), "vertex {} out of range", index);
    t.index.push_back(index);
    t.delta.emplace_back(x, y, z);
  }
  return t;
}

struct BaseMesh {
  MatX3f vertices;               // all vertices, decimetres
  std::vector<std::array<int, 4>> polygons;  // quads (4th = -1 for triangles)
};

BaseMesh read_base_obj(const fs::path& path) {
  if (!fs::exists(path)) fail(ErrorCode::kNotFound, kStage, path.string(), "missing MakeHuman base mesh");
  std::ifstream in(path);
  std::vector<Eigen::Vector3f> v;
  BaseMesh mesh;
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("v ", 0) == 0) {
      std::istringstream words(line.substr(2));
      Eigen::Vector3f p;
      words >> p.x() >> p.y() >> p.z();
      v.push_back(p);
    } else if (line.rfind("f ", 0) == 0) {
      std::istringstream words(line.substr(2));
      std::array<int, 4> poly{-1, -1, -1, -1};
      std::string token;
      int n = 0;
      while (words >> token && n < 4) poly[n++] = std::stoi(token.substr(0, token.find('/'))) - 1;
      if (n >= 3) mesh.polygons.push_back(poly);
    }
  }
  if (v.empty() || mesh.polygons.empty()) fail(ErrorCode::kBadFormat, kStage, path.string(), "no vertices or faces");
  mesh.vertices.resize(static_cast<Eigen::Index>(v.size()), 3);
  for (size_t i = 0; i < v.size(); ++i) mesh.vertices.row(static_cast<Eigen::Index>(i)) = v[i].transpose();
  return mesh;
}

std::vector<int> group_vertices(const nlohmann::json& groups, const std::string& name, const fs::path& path) {
  if (!groups.contains(name)) fail(ErrorCode::kBadFormat, kStage, path.string(), "no vertex group '{}'", name);
  std::vector<int> out;
  for (const auto& range : groups.at(name)) {
    for (int i = range.at(0).get<int>(); i <= range.at(1).get<int>(); ++i) out.push_back(i);
  }
  return out;
}

// MakeHuman's macro model: piecewise-linear weights of each macro variable's named levels.
using Levels = std::map<std::string, float>;

Levels age_levels(float a) {
  if (a < 0.5f) {
    const float baby = std::max(0.0f, 1 - a * 5.333f), young = std::max(0.0f, (a - 0.1875f) * 3.2f);
    return {{"baby", baby}, {"child", std::max(0.0f, std::min(1.0f, 5.333f * a) - young)}, {"young", young}, {"old", 0}};
  }
  const float old = std::max(0.0f, a * 2 - 1);
  return {{"baby", 0}, {"child", 0}, {"young", 1 - old}, {"old", old}};
}

Levels three_levels(float x, const std::string& suffix) {
  if (x < 0.5f) return {{"min" + suffix, 1 - 2 * x}, {"average" + suffix, 2 * x}, {"max" + suffix, 0}};
  return {{"min" + suffix, 0}, {"average" + suffix, 2 - 2 * x}, {"max" + suffix, 2 * x - 1}};
}

struct Macro {
  float gender, age, muscle, weight, height, proportions;
  std::array<float, 3> race;  // african, asian, caucasian; sums to 1
};

// Target file (relative to targets/macrodetails) -> weight, for one macro setting.
std::vector<std::pair<std::string, float>> macro_targets(const Macro& m) {
  std::vector<std::pair<std::string, float>> out;
  const Levels gender = {{"female", 1 - m.gender}, {"male", m.gender}};
  const Levels age = age_levels(m.age);
  const Levels muscle = three_levels(m.muscle, "muscle"), weight = three_levels(m.weight, "weight");
  const Levels height = {{"minheight", std::max(0.0f, 1 - 2 * m.height)}, {"maxheight", std::max(0.0f, 2 * m.height - 1)}};
  const Levels proportions = {{"uncommonproportions", std::max(0.0f, 1 - 2 * m.proportions)},
                              {"idealproportions", std::max(0.0f, 2 * m.proportions - 1)}};
  static const char* races[3] = {"african", "asian", "caucasian"};
  for (const auto& [g, wg] : gender) {
    for (const auto& [a, wa] : age) {
      if (wg * wa == 0) continue;
      for (int r = 0; r < 3; ++r) {
        if (m.race[r] > 0) out.emplace_back(std::string(races[r]) + "-" + g + "-" + a + ".target.gz", m.race[r] * wg * wa);
      }
      for (const auto& [mu, wm] : muscle) {
        for (const auto& [we, ww] : weight) {
          const float w = wg * wa * wm * ww;
          if (w == 0) continue;
          const std::string stem = g + "-" + a + "-" + mu + "-" + we;
          out.emplace_back("universal-" + stem + ".target.gz", w);
          for (const auto& [h, wh] : height) {
            if (wh > 0) out.emplace_back("height/" + stem + "-" + h + ".target.gz", w * wh);
          }
          if (a != "baby") {
            for (const auto& [p, wp] : proportions) {
              if (wp > 0) out.emplace_back("proportions/" + stem + "-" + p + ".target.gz", w * wp);
            }
          }
        }
      }
    }
  }
  return out;
}

Macro random_adult(std::mt19937& rng) {
  std::uniform_real_distribution<float> unit(0, 1);
  std::gamma_distribution<float> gamma(1.0f, 1.0f);
  Macro m;
  m.gender = unit(rng);
  m.age = 0.344f + 0.58f * unit(rng);  // 18 to 80 years in MakeHuman's age scale
  m.muscle = unit(rng);
  m.weight = unit(rng);
  m.height = unit(rng);
  m.proportions = 0.3f + 0.7f * unit(rng);
  float sum = 0;
  for (float& r : m.race) sum += (r = gamma(rng));
  for (float& r : m.race) r /= sum;
  return m;
}

// Bones of a rig ordered parents first, with head positions per sample.
struct Rig {
  std::vector<std::string> names;
  std::vector<int> parents;
  std::vector<std::vector<int>> head_vertices;  // vertices whose mean is each bone's head
};

Rig read_rig(const fs::path& path, const nlohmann::json& groups, const fs::path& groups_path) {
  const nlohmann::json rig = read_json(path);
  std::map<std::string, std::string> parent_of;
  for (const auto& [name, bone] : rig.items()) parent_of[name] = bone.value("parent", std::string());
  Rig out;
  std::set<std::string> placed;
  // Repeatedly place bones whose parent is placed (roots first).
  while (placed.size() < parent_of.size()) {
    const size_t before = placed.size();
    for (const auto& [name, parent] : parent_of) {
      if (placed.count(name) || (!parent.empty() && !placed.count(parent))) continue;
      out.names.push_back(name);
      out.parents.push_back(parent.empty() ? -1
                                           : static_cast<int>(std::find(out.names.begin(), out.names.end(), parent) -
                                                              out.names.begin()));
      const nlohmann::json& head = rig.at(name).at("head");
      const std::string strategy = head.value("strategy", std::string());
      if (strategy == "CUBE") {
        out.head_vertices.push_back(group_vertices(groups, head.at("cube_name").get<std::string>(), groups_path));
      } else if (head.contains("vertex_indices")) {
        out.head_vertices.push_back(head.at("vertex_indices").get<std::vector<int>>());
      } else {
        fail(ErrorCode::kUnsupported, kStage, path.string(), "bone {} places its head by strategy '{}'", name, strategy);
      }
      placed.insert(name);
    }
    if (placed.size() == before) fail(ErrorCode::kBadFormat, kStage, path.string(), "bone parents form a cycle or name a missing bone");
  }
  if (out.parents.empty() || out.parents[0] != -1 || std::count(out.parents.begin(), out.parents.end(), -1) != 1) {
    fail(ErrorCode::kBadFormat, kStage, path.string(), "rig must have exactly one root bone");
  }
  return out;
}

}  // namespace

BodyModelData import_makehuman(const fs::path& assets, const MakeHumanOptions& options, MakeHumanReport* report) {
  if (!fs::is_directory(assets)) fail(ErrorCode::kNotFound, kStage, assets.string(), "not a folder of MakeHuman assets");
  const fs::path obj_path = assets / "3dobjs" / "base.obj";
  const fs::path groups_path = assets / "mesh_metadata" / "basemesh_vertex_groups.json";
  const fs::path rig_path = assets / "rigs" / "standard" / "rig.cmu_mb.json";
  const fs::path weights_path = assets / "rigs" / "standard" / "weights.cmu_mb.json";
  const fs::path targets = assets / "targets" / "macrodetails";
  for (const fs::path& p : {obj_path, groups_path, rig_path, weights_path}) {
    if (!fs::exists(p)) fail(ErrorCode::kNotFound, kStage, p.string(), "missing MakeHuman asset file");
  }
  if (!fs::is_directory(targets)) fail(ErrorCode::kNotFound, kStage, targets.string(), "missing macro targets folder");

  const BaseMesh base = read_base_obj(obj_path);
  const int all_vertices = static_cast<int>(base.vertices.rows());
  const nlohmann::json groups = read_json(groups_path);
  const std::vector<int> body = group_vertices(groups, "body", groups_path);
  std::vector<int> body_index(static_cast<size_t>(all_vertices), -1);  // base vertex -> body vertex
  for (size_t i = 0; i < body.size(); ++i) body_index[body[i]] = static_cast<int>(i);
  const int nv = static_cast<int>(body.size());

  // Faces of the body only, quads split in two.
  std::vector<Eigen::Vector3i> faces;
  for (const auto& poly : base.polygons) {
    const int n = poly[3] < 0 ? 3 : 4;
    bool inside = true;
    for (int k = 0; k < n; ++k) inside = inside && poly[k] < all_vertices && body_index[poly[k]] >= 0;
    if (!inside) continue;
    faces.emplace_back(body_index[poly[0]], body_index[poly[1]], body_index[poly[2]]);
    if (n == 4) faces.emplace_back(body_index[poly[0]], body_index[poly[2]], body_index[poly[3]]);
  }

  const Rig rig = read_rig(rig_path, groups, groups_path);
  const int nj = static_cast<int>(rig.names.size());

  // Macro samples: full base mesh (helpers included, they place the joints) per sample.
  std::mt19937 rng(options.seed);
  std::vector<Macro> macros;
  macros.push_back({0.5f, 0.5f, 0.5f, 0.5f, 0.5f, 0.5f, {1.0f / 3, 1.0f / 3, 1.0f / 3}});  // MakeHuman's default human
  while (static_cast<int>(macros.size()) < options.samples) macros.push_back(random_adult(rng));
  std::map<std::string, Target> cache;
  for (const Macro& m : macros) {
    for (const auto& [file, weight] : macro_targets(m)) {
      if (!cache.count(file)) cache.emplace(file, read_target(targets / file, all_vertices));
    }
  }
  spdlog::info("MakeHuman: {} macro targets, {} samples", cache.size(), macros.size());

  std::vector<MatX3f> samples(macros.size());
  std::vector<MatX3f> sample_joints(macros.size());
  parallel_for(0, static_cast<int64_t>(macros.size()), 1, [&](int64_t b, int64_t e) {
    for (int64_t s = b; s < e; ++s) {
      MatX3f full = base.vertices;
      for (const auto& [file, weight] : macro_targets(macros[s])) {
        const Target& t = cache.at(file);
        for (size_t i = 0; i < t.index.size(); ++i) full.row(t.index[i]) += weight * t.delta[i].transpose();
      }
      full *= kDecimetre;
      // Feet on the ground: every sample stands on y = 0.
      float lowest = std::numeric_limits<float>::infinity();
      for (int v : body) lowest = std::min(lowest, full(v, 1));
      full.col(1).array() -= lowest;
      MatX3f joints(nj, 3);
      for (int j = 0; j < nj; ++j) {
        Eigen::RowVector3f sum = Eigen::RowVector3f::Zero();
        for (int v : rig.head_vertices[j]) sum += full.row(v);
        joints.row(j) = sum / static_cast<float>(rig.head_vertices[j].size());
      }
      MatX3f body_vertices(nv, 3);
      for (int i = 0; i < nv; ++i) body_vertices.row(i) = full.row(body[i]);
      samples[s] = std::move(body_vertices);
      sample_joints[s] = std::move(joints);
    }
  });

  // PCA over the samples (through the N x N Gram matrix: N << 3V).
  const Eigen::Index n = static_cast<Eigen::Index>(samples.size());
  Eigen::MatrixXd data(n, 3 * nv);
  for (Eigen::Index s = 0; s < n; ++s) {
    for (int i = 0; i < nv; ++i) {
      for (int a = 0; a < 3; ++a) data(s, 3 * i + a) = samples[s](i, a);
    }
  }
  const Eigen::RowVectorXd mean = data.colwise().mean();
  data.rowwise() -= mean;
  const Eigen::MatrixXd gram = data * data.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(gram);
  const Eigen::VectorXd values = eig.eigenvalues().reverse();
  const Eigen::MatrixXd vectors = eig.eigenvectors().rowwise().reverse();
  const int components = std::min<int>(options.components, static_cast<int>(n) - 1);
  const double total = values.sum();
  const double kept = values.head(components).sum();

  BodyModelData model;
  model.name = "makehuman";
  model.source = assets.string();
  model.licence = "CC0 1.0 (MakeHuman assets, makehumancommunity.org)";
  model.template_vertices.resize(nv, 3);
  for (int i = 0; i < nv; ++i) {
    for (int a = 0; a < 3; ++a) model.template_vertices(i, a) = static_cast<float>(mean(3 * i + a));
  }
  model.faces.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (size_t f = 0; f < faces.size(); ++f) model.faces.row(static_cast<Eigen::Index>(f)) = faces[f].transpose();
  model.shape_directions.resize(3 * nv, components);
  for (int c = 0; c < components; ++c) {
    // Unit-variance betas, like SMPL's: direction = principal axis * standard deviation.
    const Eigen::VectorXd axis = data.transpose() * vectors.col(c) / std::sqrt(std::max(values(c), 1e-30));
    const double sigma = std::sqrt(std::max(values(c), 0.0) / static_cast<double>(n - 1));
    model.shape_directions.col(c) = (axis * sigma).cast<float>();
    model.shape_names.push_back("pc" + std::to_string(c + 1));
  }
  model.parents = rig.parents;
  model.joint_names = rig.names;
  model.rest_pose = "apose";

  // Skinning weights of the body vertices, renormalised (helpers dropped).
  const nlohmann::json weights = read_json(weights_path).at("weights");
  model.skinning_weights = MatXf::Zero(nv, nj);
  for (int j = 0; j < nj; ++j) {
    if (!weights.contains(rig.names[j])) continue;
    for (const auto& entry : weights.at(rig.names[j])) {
      const int v = entry.at(0).get<int>();
      if (v >= 0 && v < all_vertices && body_index[v] >= 0) model.skinning_weights(body_index[v], j) += entry.at(1).get<float>();
    }
  }
  for (int i = 0; i < nv; ++i) {
    const float sum = model.skinning_weights.row(i).sum();
    if (!(sum > 0)) fail(ErrorCode::kBadFormat, kStage, weights_path.string(), "body vertex {} has no skinning weight", body[i]);
    model.skinning_weights.row(i) /= sum;
  }
  // MakeHuman's weights change sharply across the elbows; widen the transitions so bent
  // elbows do not fold the skin inside the bend.
  model.skinning_weights = smooth_skinning_weights(model.skinning_weights, model.parents, model.faces, options.weight_smoothing);

  // Joint regressor over the samples' joints.
  MatX3f mean_joints = MatX3f::Zero(nj, 3);
  for (const MatX3f& j : sample_joints) mean_joints += j;
  mean_joints /= static_cast<float>(sample_joints.size());
  std::vector<std::vector<int>> candidates;
  for (int j = 0; j < nj; ++j) candidates.push_back(nearest_vertices(model.template_vertices, mean_joints.row(j).transpose(), 96));
  // Fit on 80% of the samples, report the error on the other 20%.
  const size_t fit_count = std::max<size_t>(1, samples.size() * 4 / 5);
  const std::vector<MatX3f> fit_samples(samples.begin(), samples.begin() + fit_count);
  const std::vector<MatX3f> fit_joints(sample_joints.begin(), sample_joints.begin() + fit_count);
  model.joint_regressor = fit_joint_regressor(fit_samples, fit_joints, candidates);
  double error = 0;
  size_t held_out = 0;
  for (size_t s = fit_count; s < samples.size(); ++s, ++held_out) {
    error += ((model.joint_regressor * samples[s]) - sample_joints[s]).rowwise().norm().mean();
  }
  error = held_out > 0 ? error / static_cast<double>(held_out) : 0.0;

  model.smpl_joints = smpl_joint_map(model, kCmuForSmpl);
  model.blazepose = derive_blazepose_map(model);
  model.validate();
  if (report) {
    report->explained_variance = kept / total;
    report->regressor_error_m = error;
  }
  spdlog::info("MakeHuman: {} vertices, {} faces, {} joints, {} shape components explain {:.2f}% of the macro-model "
               "variance; joint regressor error {:.2f} mm on held-out samples",
               nv, faces.size(), nj, components, 100 * kept / total, 1000 * error);
  return model;
}

BodyModelData makehuman_body_cached(const fs::path& assets) {
  const std::string key = std::to_string(std::hash<std::string>()(fs::absolute(assets).lexically_normal().string()));
  const fs::path path = cache_dir() / "models" / ("makehuman-" + key + "-v" + std::to_string(kCacheVersion) + ".npz");
  if (fs::exists(path)) {
    try {
      return load_body_npz(path);
    } catch (const Error& e) {
      spdlog::warn("recompiling MakeHuman: cached {} is unreadable ({})", path.string(), e.what());
    }
  }
  BodyModelData model = import_makehuman(assets);
  try {
    save_body_npz(path, model);
  } catch (const Error& e) {
    spdlog::warn("cannot cache the MakeHuman model at {}: {}", path.string(), e.what());
  }
  return model;
}

}  // namespace atu::body
