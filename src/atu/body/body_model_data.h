// Everything that defines a linear-blend-skinned body model, as plain Eigen data: what the
// three sources (SMPL-family .npz, compiled MakeHuman assets, the built-in default) produce,
// what .npz files store, and what BodyModel (body_model.h) turns into tensors.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "atu/core/matrix_types.h"

namespace atu::body {

// K named points as linear combinations of a model's joints and vertices:
// point_k = sum_j from_joints(k,j) joint_j + sum_v from_vertices(k,v) vertex_v.
struct PointMap {
  std::vector<std::string> names;  // (K)
  MatXf from_joints;               // (K,J)
  MatXf from_vertices;             // (K,V)
  std::vector<char> valid;         // (K) 0 where the model has no such point

  int size() const { return static_cast<int>(names.size()); }
};

struct BodyModelData {
  std::string name;        // "default", "makehuman", "smpl", ...
  std::string source;      // file it came from, or "built-in"
  std::string licence;     // of the data (CC0, SMPL's licence, atu's)
  std::string rest_pose = "tpose";  // "tpose" or "apose": the pose of the template

  MatX3f template_vertices;           // (V,3) metres, +Y up, facing +Z
  MatX3i faces;                       // (F,3)
  std::vector<int> parents;           // (J) parent joint, -1 for the root; parents[j] < j
  std::vector<std::string> joint_names;  // (J)
  MatXf joint_regressor;              // (J,V) rest joints = joint_regressor * vertices
  MatXf skinning_weights;             // (V,J) rows sum to 1
  MatXf shape_directions;             // (3V,S) row 3v+k: d vertex_v[k] / d beta
  std::vector<std::string> shape_names;  // (S) meaning of each beta, or empty
  MatXf pose_correctives;             // (3V, 9(J-1)) or empty (SMPL's posedirs)

  PointMap smpl_joints;  // the 24 SMPL joints (joint_names.h)
  PointMap blazepose;    // the 33 BlazePose landmarks

  int num_vertices() const { return static_cast<int>(template_vertices.rows()); }
  int num_joints() const { return static_cast<int>(parents.size()); }
  int num_shapes() const { return static_cast<int>(shape_directions.cols()); }
  int joint_index(const std::string& joint_name) const;  // -1 if absent

  // Throws atu::Error (kBadValue) naming `source` and the inconsistent field.
  void validate() const;
};

// Writes the SMPL .npz layout (v_template, f, J_regressor, weights, kintree_table, shapedirs,
// posedirs) plus atu's keys (joint and shape names, point maps, provenance). Atomic.
void save_body_npz(const std::filesystem::path& path, const BodyModelData& model);

// Reads an SMPL-family .npz (SMPL, SMPL+H, SMPL-X: C or Fortran order, float32/64,
// uint32/int64 faces) or a file save_body_npz wrote. Throws atu::Error naming the file and
// the key for a missing key, mismatched shapes or non-finite values.
BodyModelData load_body_npz(const std::filesystem::path& path);

}  // namespace atu::body
