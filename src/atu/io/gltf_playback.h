// Plays back a glTF binary's first mesh at the keyframes of its first animation, the way a
// viewer does: node TRS from the channels, morph weights, linear blend skinning. atu uses it
// to check the files it exports (frame k of animation.glb must be the tracked mesh k) and
// tests use it to read them back independently of the writer.
#pragma once

#include <filesystem>
#include <memory>
#include <vector>

#include "atu/core/matrix_types.h"

namespace atu::io {

class GltfPlayback {
 public:
  // Throws atu::Error naming the file: kNotFound, kBadFormat (not a glTF binary, no mesh,
  // accessors out of range).
  explicit GltfPlayback(const std::filesystem::path& path);
  ~GltfPlayback();
  GltfPlayback(const GltfPlayback&) = delete;
  GltfPlayback& operator=(const GltfPlayback&) = delete;

  int num_vertices() const;
  int num_faces() const;
  int num_morph_targets() const;
  bool skinned() const;
  int num_joints() const;  // 0 without a skin
  const std::vector<float>& keyframe_times() const;  // of the first animation (empty: none)
  MatX3i faces() const;
  // World positions of the mesh at keyframe k (0 <= k < keyframe_times().size()), (V,3).
  MatX3f positions(int keyframe) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace atu::io
