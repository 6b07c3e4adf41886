#include "atu/body/body_model_data.h"

#include <cmath>
#include <sstream>

#include "atu/body/joint_names.h"
#include "atu/body/point_maps.h"
#include "atu/core/error.h"
#include "atu/io/npy.h"

namespace atu::body {
namespace {

constexpr const char* kLoadStage = "body model load";

// An (rows, cols) float matrix from an array of any numeric dtype; throws naming key on a
// shape mismatch or non-finite values.
MatXf matrix(const io::NpyArray& a, int64_t rows, int64_t cols, const std::string& key, const std::filesystem::path& path) {
  if (a.size() != rows * cols) {
    std::string shape;
    for (int64_t d : a.shape) shape += (shape.empty() ? "" : ",") + std::to_string(d);
    fail(ErrorCode::kBadValue, kLoadStage, path.string(), "key '{}' has shape ({}), expected {} values ({} x {})", key,
         shape, rows * cols, rows, cols);
  }
  const std::vector<float> values = a.values<float>(path.string() + ":" + key);
  MatXf m = Eigen::Map<const MatXf>(values.data(), rows, cols);
  if (!m.allFinite()) fail(ErrorCode::kBadValue, kLoadStage, path.string(), "key '{}' holds NaN or Inf values", key);
  return m;
}

void expect_dims(const io::NpyArray& a, size_t dims, const std::string& key, const std::filesystem::path& path) {
  if (a.shape.size() != dims) {
    fail(ErrorCode::kBadValue, kLoadStage, path.string(), "key '{}' has {} dimensions, expected {}", key, a.shape.size(), dims);
  }
}

std::vector<float> flatten(const MatXf& m) { return std::vector<float>(m.data(), m.data() + m.size()); }

void put_point_map(io::NpzArchive& npz, const std::string& prefix, const PointMap& map) {
  npz["atu_" + prefix + "_names"] = io::make_text_lines(map.names);
  npz["atu_" + prefix + "_from_joints"] = io::make_array({map.from_joints.rows(), map.from_joints.cols()}, flatten(map.from_joints));
  npz["atu_" + prefix + "_from_vertices"] =
      io::make_array({map.from_vertices.rows(), map.from_vertices.cols()}, flatten(map.from_vertices));
  std::vector<int32_t> valid(map.valid.begin(), map.valid.end());
  npz["atu_" + prefix + "_valid"] = io::make_array({static_cast<int64_t>(valid.size())}, valid);
}

bool get_point_map(const io::NpzArchive& npz, const std::string& prefix, int joints, int vertices,
                   const std::filesystem::path& path, PointMap& map) {
  if (!npz.count("atu_" + prefix + "_names")) return false;
  map.names = npz.at("atu_" + prefix + "_names").text_lines();
  const int64_t k = static_cast<int64_t>(map.names.size());
  map.from_joints = matrix(io::require(npz, "atu_" + prefix + "_from_joints", path), k, joints, "atu_" + prefix + "_from_joints", path);
  map.from_vertices =
      matrix(io::require(npz, "atu_" + prefix + "_from_vertices", path), k, vertices, "atu_" + prefix + "_from_vertices", path);
  const std::vector<int32_t> valid = io::require(npz, "atu_" + prefix + "_valid", path).values<int32_t>();
  map.valid.assign(valid.begin(), valid.end());
  if (static_cast<int64_t>(map.valid.size()) != k) fail(ErrorCode::kBadValue, kLoadStage, path.string(), "atu_{}_valid has the wrong length", prefix);
  return true;
}

// Joint names of the SMPL family by joint count (smplx's orders).
std::vector<std::string> smpl_family_joint_names(int joints) {
  std::vector<std::string> names(kSmplJointNames.begin(), kSmplJointNames.begin() + 22);
  static const char* fingers[] = {"index1", "index2", "index3", "middle1", "middle2", "middle3", "pinky1", "pinky2",
                                  "pinky3", "ring1",  "ring2",  "ring3",  "thumb1",  "thumb2",  "thumb3"};
  auto add_hands = [&] {
    for (const char* side : {"left_", "right_"}) {
      for (const char* f : fingers) names.push_back(std::string(side) + f);
    }
  };
  if (joints == 24) {
    names.push_back("left_hand");
    names.push_back("right_hand");
  } else if (joints == 52) {
    add_hands();  // SMPL+H
  } else if (joints == 55) {
    names.push_back("jaw");  // SMPL-X
    names.push_back("left_eye_smplhf");
    names.push_back("right_eye_smplhf");
    add_hands();
  } else {
    names.clear();
    for (int j = 0; j < joints; ++j) names.push_back("joint_" + std::to_string(j));
  }
  return names;
}

}  // namespace

int BodyModelData::joint_index(const std::string& joint_name) const {
  for (size_t j = 0; j < joint_names.size(); ++j) {
    if (joint_names[j] == joint_name) return static_cast<int>(j);
  }
  return -1;
}

void BodyModelData::validate() const {
  const std::string where = source.empty() ? name : source;
  auto bad = [&](const std::string& what) { fail(ErrorCode::kBadValue, "body model", where, "{}", what); };
  const int v = num_vertices(), j = num_joints();
  if (v == 0) bad("no template vertices");
  if (faces.rows() == 0) bad("no faces");
  if (j == 0) bad("no joints");
  if (faces.minCoeff() < 0 || faces.maxCoeff() >= v) bad("faces index vertices out of range");
  if (static_cast<int>(joint_names.size()) != j) bad("joint_names and parents differ in length");
  for (int k = 0; k < j; ++k) {
    if (parents[k] >= k || (parents[k] < 0 && k != 0) || (k == 0 && parents[k] != -1)) {
      bad("parents must list each joint after its parent, with the root first");
    }
  }
  if (joint_regressor.rows() != j || joint_regressor.cols() != v) bad("J_regressor must be (J,V)");
  if (skinning_weights.rows() != v || skinning_weights.cols() != j) bad("weights must be (V,J)");
  if (shape_directions.rows() != 3 * v) bad("shapedirs must be (V,3,S)");
  if (pose_correctives.size() > 0 && (pose_correctives.rows() != 3 * v || pose_correctives.cols() != 9 * (j - 1))) {
    bad("posedirs must be (V,3,9(J-1))");
  }
  if (!template_vertices.allFinite() || !joint_regressor.allFinite() || !skinning_weights.allFinite() ||
      !shape_directions.allFinite() || !pose_correctives.allFinite()) {
    bad("holds NaN or Inf values");
  }
  const float worst_sum = (skinning_weights.rowwise().sum().array() - 1.0f).abs().maxCoeff();
  if (worst_sum > 1e-3f) bad("skinning weights of some vertex do not sum to 1 (off by " + std::to_string(worst_sum) + ")");
  for (const PointMap* map : {&smpl_joints, &blazepose}) {
    if (map->size() == 0) continue;
    if (map->from_joints.cols() != j || map->from_vertices.cols() != v) bad("a point map does not match the model's size");
  }
}

void save_body_npz(const std::filesystem::path& path, const BodyModelData& m) {
  m.validate();
  const int64_t v = m.num_vertices(), j = m.num_joints(), s = m.num_shapes();
  io::NpzArchive npz;
  npz["v_template"] = io::make_array({v, 3}, std::vector<float>(m.template_vertices.data(), m.template_vertices.data() + v * 3));
  npz["f"] = io::make_array({m.faces.rows(), 3}, std::vector<int32_t>(m.faces.data(), m.faces.data() + m.faces.size()));
  npz["J_regressor"] = io::make_array({j, v}, flatten(m.joint_regressor));
  npz["weights"] = io::make_array({v, j}, flatten(m.skinning_weights));
  std::vector<int64_t> kintree(static_cast<size_t>(2 * j));
  for (int64_t k = 0; k < j; ++k) {
    kintree[k] = m.parents[k];
    kintree[j + k] = k;
  }
  npz["kintree_table"] = io::make_array({2, j}, kintree);
  npz["shapedirs"] = io::make_array({v, 3, s}, flatten(m.shape_directions));
  if (m.pose_correctives.size() > 0) {
    npz["posedirs"] = io::make_array({v, 3, m.pose_correctives.cols()}, flatten(m.pose_correctives));
  }
  npz["atu_format"] = io::make_text("atu body model 1");
  npz["atu_name"] = io::make_text(m.name);
  npz["atu_source"] = io::make_text(m.source);
  npz["atu_licence"] = io::make_text(m.licence);
  npz["atu_rest_pose"] = io::make_text(m.rest_pose);
  npz["atu_joint_names"] = io::make_text_lines(m.joint_names);
  npz["atu_shape_names"] = io::make_text_lines(m.shape_names);
  put_point_map(npz, "smpl", m.smpl_joints);
  put_point_map(npz, "blazepose", m.blazepose);
  io::write_npz(path, npz);
}

BodyModelData load_body_npz(const std::filesystem::path& path) {
  const io::NpzArchive npz = io::read_npz(path);
  BodyModelData m;
  m.source = path.string();
  const io::NpyArray& v_template = io::require(npz, "v_template", path);
  expect_dims(v_template, 2, "v_template", path);
  const int64_t v = v_template.shape[0];
  m.template_vertices = matrix(v_template, v, 3, "v_template", path);

  const io::NpyArray& f = io::require(npz, "f", path);
  expect_dims(f, 2, "f", path);
  const std::vector<int64_t> face_values = f.values<int64_t>(path.string() + ":f");
  if (f.shape[1] != 3) fail(ErrorCode::kBadValue, kLoadStage, path.string(), "key 'f' must be (F,3)");
  m.faces.resize(f.shape[0], 3);
  for (int64_t i = 0; i < f.shape[0] * 3; ++i) {
    if (face_values[i] < 0 || face_values[i] >= v) {
      fail(ErrorCode::kBadValue, kLoadStage, path.string(), "key 'f' indexes vertex {} of {}", face_values[i], v);
    }
    m.faces.data()[i] = static_cast<int>(face_values[i]);
  }

  const io::NpyArray& kintree = io::require(npz, "kintree_table", path);
  expect_dims(kintree, 2, "kintree_table", path);
  if (kintree.shape[0] != 2) fail(ErrorCode::kBadValue, kLoadStage, path.string(), "key 'kintree_table' must be (2,J)");
  const int64_t j = kintree.shape[1];
  const std::vector<int64_t> tree = kintree.values<int64_t>();
  m.parents.resize(static_cast<size_t>(j));
  for (int64_t k = 0; k < j; ++k) {
    const int64_t parent = tree[k];
    // The root's parent is -1 or a large number (uint32 max in the official files).
    m.parents[k] = (parent < 0 || parent >= j) ? -1 : static_cast<int>(parent);
  }
  m.joint_regressor = matrix(io::require(npz, "J_regressor", path), j, v, "J_regressor", path);
  m.skinning_weights = matrix(io::require(npz, "weights", path), v, j, "weights", path);
  const io::NpyArray& shapedirs = io::require(npz, "shapedirs", path);
  expect_dims(shapedirs, 3, "shapedirs", path);
  if (shapedirs.shape[0] != v || shapedirs.shape[1] != 3) {
    fail(ErrorCode::kBadValue, kLoadStage, path.string(), "key 'shapedirs' must be (V,3,S) with V={}", v);
  }
  m.shape_directions = matrix(shapedirs, 3 * v, shapedirs.shape[2], "shapedirs", path);
  if (npz.count("posedirs")) {
    const io::NpyArray& posedirs = npz.at("posedirs");
    expect_dims(posedirs, 3, "posedirs", path);
    if (posedirs.shape[0] != v || posedirs.shape[1] != 3 || posedirs.shape[2] != 9 * (j - 1)) {
      fail(ErrorCode::kBadValue, kLoadStage, path.string(), "key 'posedirs' must be (V,3,{})", 9 * (j - 1));
    }
    m.pose_correctives = matrix(posedirs, 3 * v, posedirs.shape[2], "posedirs", path);
  }

  auto text = [&](const char* key, const std::string& fallback) {
    return npz.count(key) ? npz.at(key).text() : fallback;
  };
  const bool atu_file = npz.count("atu_format") > 0;
  m.name = text("atu_name", "smpl");
  m.licence = text("atu_licence", "SMPL-family model: the licence you accepted from its authors (not redistributable)");
  m.rest_pose = text("atu_rest_pose", "tpose");
  m.joint_names = atu_file ? npz.at("atu_joint_names").text_lines() : smpl_family_joint_names(static_cast<int>(j));
  if (static_cast<int64_t>(m.joint_names.size()) != j) {
    fail(ErrorCode::kBadValue, kLoadStage, path.string(), "atu_joint_names has {} names for {} joints", m.joint_names.size(), j);
  }
  if (npz.count("atu_shape_names")) m.shape_names = npz.at("atu_shape_names").text_lines();
  // Reorder check before the maps, which assume a valid tree.
  m.validate();
  if (!get_point_map(npz, "smpl", static_cast<int>(j), static_cast<int>(v), path, m.smpl_joints)) {
    m.smpl_joints = smpl_joint_map_by_name(m);
  }
  if (!get_point_map(npz, "blazepose", static_cast<int>(j), static_cast<int>(v), path, m.blazepose)) {
    m.blazepose = derive_blazepose_map(m);
  }
  m.validate();
  return m;
}

}  // namespace atu::body
