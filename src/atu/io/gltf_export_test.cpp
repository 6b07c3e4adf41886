#include <gtest/gtest.h>

#include <cmath>

#include "atu/core/atomic_file.h"
#include "atu/core/error.h"
#include "atu/core/testing.h"
#include "atu/io/gltf_export.h"
#include "atu/io/gltf_playback.h"

namespace atu::io {
namespace {
namespace fs = std::filesystem;

// A bar of 2 x 4 segments along +Y (rings of 4 vertices), tall enough to bend at a joint.
void bar(MatX3f& vertices, MatX3i& faces) {
  const int rings = 5;
  vertices.resize(rings * 4, 3);
  for (int r = 0; r < rings; ++r) {
    const float y = 0.25f * r;
    vertices.row(4 * r + 0) << -0.1f, y, -0.1f;
    vertices.row(4 * r + 1) << 0.1f, y, -0.1f;
    vertices.row(4 * r + 2) << 0.1f, y, 0.1f;
    vertices.row(4 * r + 3) << -0.1f, y, 0.1f;
  }
  faces.resize((rings - 1) * 8, 3);
  int f = 0;
  for (int r = 0; r + 1 < rings; ++r) {
    for (int i = 0; i < 4; ++i) {
      const int a = 4 * r + i, b = 4 * r + (i + 1) % 4, c = a + 4, d = b + 4;
      faces.row(f++) << a, b, d;
      faces.row(f++) << a, d, c;
    }
  }
}

TEST(GltfExport, MorphAnimationPlaysBackEveryFrame) {
  MorphAnimation a;
  MatX3f base;
  bar(base, a.faces);
  a.fps = 24;
  for (int k = 0; k < 7; ++k) {
    MatX3f v = base;
    for (Eigen::Index i = 0; i < v.rows(); ++i) v(i, 0) += 0.05f * k * v(i, 1) + 0.01f * std::sin(0.3f * (k + i));
    a.frames.push_back(v);
  }
  const fs::path path = testing::fresh_temp_dir("gltf_morph") / "a.glb";
  write_morph_animation_glb(path, a);
  const GltfPlayback glb(path);
  EXPECT_EQ(glb.num_vertices(), base.rows());
  EXPECT_EQ(glb.num_faces(), a.faces.rows());
  EXPECT_EQ(glb.num_morph_targets(), 7);
  EXPECT_FALSE(glb.skinned());
  EXPECT_EQ(glb.faces(), a.faces);
  ASSERT_EQ(glb.keyframe_times().size(), 7u);
  for (int k = 0; k < 7; ++k) {
    EXPECT_NEAR(glb.keyframe_times()[k], k / 24.0, 1e-6);
    EXPECT_LT((glb.positions(k) - a.frames[k]).cwiseAbs().maxCoeff(), 1e-6f) << "frame " << k;
  }
}

SkinnedAnimation bent_bar(int frames) {
  SkinnedAnimation a;
  bar(a.vertices, a.faces);
  a.joint_names = {"root", "middle"};
  a.parents = {-1, 0};
  a.joint_offsets.resize(2, 3);
  a.joint_offsets << 0, 0, 0, 0, 0.5f, 0;
  a.joints.resize(a.vertices.rows(), 4);
  a.weights.resize(a.vertices.rows(), 4);
  for (Eigen::Index v = 0; v < a.vertices.rows(); ++v) {
    const float w = std::clamp((a.vertices(v, 1) - 0.25f) / 0.5f, 0.0f, 1.0f);  // blend around the middle
    a.joints.row(v) << 0, 1, 0, 0;
    a.weights.row(v) << 1 - w, w, 0, 0;
  }
  Eigen::Matrix4f scene = Eigen::Matrix4f::Identity();
  scene.topLeftCorner<3, 3>() = Eigen::AngleAxisf(0.3f, Eigen::Vector3f::UnitY()).toRotationMatrix() * 2.0f;
  scene.topRightCorner<3, 1>() << 1, 2, 3;
  a.scene_from_world = scene;
  a.root_scale = 0.5f;
  for (int k = 0; k < frames; ++k) {
    a.root_translation.emplace_back(0.1f * k, 0, 0);
    a.root_rotation.emplace_back(Eigen::AngleAxisf(0.2f * k, Eigen::Vector3f::UnitZ()));
    a.joint_rotation.push_back({Eigen::Quaternionf(Eigen::AngleAxisf(0.05f * k, Eigen::Vector3f::UnitX())),
                                Eigen::Quaternionf(Eigen::AngleAxisf(0.3f * k, Eigen::Vector3f::UnitZ()))});
  }
  return a;
}

TEST(GltfExport, SkinnedAnimationPlaysBackAsItsSkinning) {
  const SkinnedAnimation a = bent_bar(5);
  const fs::path path = testing::fresh_temp_dir("gltf_skin") / "s.glb";
  write_skinned_animation_glb(path, a);
  const GltfPlayback glb(path);
  EXPECT_TRUE(glb.skinned());
  EXPECT_EQ(glb.num_joints(), 2);
  EXPECT_EQ(glb.num_vertices(), a.vertices.rows());
  ASSERT_EQ(glb.keyframe_times().size(), 5u);
  // Frame 0 is the bind pose: the mesh as given.
  EXPECT_LT((glb.positions(0) - a.vertices).cwiseAbs().maxCoeff(), 1e-5f);
  EXPECT_LT((skinned_positions(a, 0) - a.vertices).cwiseAbs().maxCoeff(), 1e-5f);
  for (int k = 1; k < 5; ++k) {
    const MatX3f expected = skinned_positions(a, k);
    EXPECT_LT((glb.positions(k) - expected).cwiseAbs().maxCoeff(), 1e-4f) << "frame " << k;
    EXPECT_GT((expected - a.vertices).cwiseAbs().maxCoeff(), 0.05f) << "frame " << k << " should move";
  }
  // The top ring bends about the middle joint: rigidly, distances to it are kept.
  const MatX3f last = glb.positions(4);
  EXPECT_NEAR((last.row(19) - last.row(16)).norm(), (a.vertices.row(19) - a.vertices.row(16)).norm() * 2 * 0.5f, 1e-4f);
}

TEST(GltfExport, RefusesBadInput) {
  const fs::path dir = testing::fresh_temp_dir("gltf_bad");
  MorphAnimation empty;
  EXPECT_THROW(write_morph_animation_glb(dir / "e.glb", empty), Error);
  MorphAnimation nan;
  MatX3f v;
  bar(v, nan.faces);
  nan.frames = {v, v};
  nan.frames[1](3, 1) = std::nanf("");
  EXPECT_THROW(write_morph_animation_glb(dir / "n.glb", nan), Error);
  MorphAnimation sizes;
  sizes.faces = nan.faces;
  sizes.frames = {v, MatX3f(v.topRows(8))};
  EXPECT_THROW(write_morph_animation_glb(dir / "s.glb", sizes), Error);
  SkinnedAnimation skin = bent_bar(3);
  skin.parents = {-1, 1};
  EXPECT_THROW(write_skinned_animation_glb(dir / "p.glb", skin), Error);
  skin = bent_bar(3);
  skin.joint_rotation[2][1] = Eigen::Quaternionf(0, 0, 0, 0);
  EXPECT_THROW(write_skinned_animation_glb(dir / "q.glb", skin), Error);
  EXPECT_FALSE(fs::exists(dir / "e.glb") || fs::exists(dir / "n.glb") || fs::exists(dir / "q.glb"));
  // Not a folder: the write fails as an I/O error, leaving nothing behind.
  MorphAnimation ok;
  bar(v, ok.faces);
  ok.frames = {v};
  write_file_atomic(dir / "file", "x", "test");
  EXPECT_THROW(write_morph_animation_glb(dir / "file" / "a.glb", ok), Error);
  EXPECT_THROW(GltfPlayback(dir / "missing.glb"), Error);
  EXPECT_THROW(GltfPlayback(dir / "file"), Error);
}

}  // namespace
}  // namespace atu::io
