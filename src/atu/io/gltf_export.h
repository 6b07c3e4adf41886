// Animated meshes as glTF 2.0 binary (.glb), written with tinygltf (Debian's libtinygltf):
//   - morph-target animation: the mesh at frame 0 plus one morph target per frame and a
//     `weights` channel that is one-hot at frame k's time (linear in between), so every
//     importer that plays morph animations (three.js, Blender) shows the tracked meshes
//     exactly; assimp drops morph animations on export, hence tinygltf.
//   - skinned animation: the mesh bound to a joint hierarchy (the body model's skeleton)
//     with rotation channels per joint and a root transform, so artists can edit the motion.
// Both are written to a temporary name and renamed into place.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "atu/core/matrix_types.h"

namespace atu::io {

struct MorphAnimation {
  std::string name = "atu";
  MatX3i faces;                // (F,3)
  std::vector<MatX3f> frames;  // T x (V,3) vertex positions; frame 0 is the base mesh
  double fps = 30.0;
};

// Throws atu::Error (kBadValue) for no frames, frames of different sizes, non-finite
// positions or face indices out of range; (kIo) when the file cannot be written.
void write_morph_animation_glb(const std::filesystem::path& path, const MorphAnimation& animation);

struct SkinnedAnimation {
  std::string name = "atu";
  MatX3f vertices;  // (V,3) the mesh as it is at frame 0 (the bind pose)
  MatX3i faces;     // (F,3)
  Eigen::Matrix<int, Eigen::Dynamic, 4, Eigen::RowMajor> joints;      // (V,4) joint indices
  Eigen::Matrix<float, Eigen::Dynamic, 4, Eigen::RowMajor> weights;   // (V,4), rows sum to 1
  std::vector<std::string> joint_names;  // (J)
  std::vector<int> parents;              // (J), parents[0] = -1, parents[j] < j
  MatX3f joint_offsets;                  // (J,3) rest translation from the parent (joint 0: from the body origin)
  // Constant transform above the body (e.g. file_from_normalised); a similarity.
  Eigen::Matrix4f scene_from_world = Eigen::Matrix4f::Identity();
  // Per frame: world_from_body = T * R * s (the body's root transform), and local joint rotations.
  std::vector<Eigen::Vector3f> root_translation;         // (T)
  std::vector<Eigen::Quaternionf> root_rotation;         // (T)
  float root_scale = 1.0f;
  std::vector<std::vector<Eigen::Quaternionf>> joint_rotation;  // T x (J)
  double fps = 30.0;
};

// The inverse bind matrices are those of frame 0, so frame 0 reproduces `vertices` exactly.
// Throws atu::Error (kBadValue) for inconsistent sizes or non-finite values; (kIo) on write.
void write_skinned_animation_glb(const std::filesystem::path& path, const SkinnedAnimation& animation);

// Linear blend skinning of frame k as a glTF viewer computes it (for reporting the skinning
// error against the morph targets): (V,3).
MatX3f skinned_positions(const SkinnedAnimation& animation, int frame);

}  // namespace atu::io
