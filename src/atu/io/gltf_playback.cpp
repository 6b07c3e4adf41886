#include "atu/io/gltf_playback.h"

#include "atu/io/tinygltf_config.h"
#include <tiny_gltf.h>

#include <Eigen/Geometry>
#include <cstring>
#include <functional>
#include <map>

#include "atu/core/error.h"

namespace atu::io {
namespace {

constexpr const char* kStage = "glTF read";

int components_of(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR: return 1;
    case TINYGLTF_TYPE_VEC2: return 2;
    case TINYGLTF_TYPE_VEC3: return 3;
    case TINYGLTF_TYPE_VEC4: return 4;
    case TINYGLTF_TYPE_MAT4: return 16;
    default: return 0;
  }
}

}  // namespace

struct GltfPlayback::Impl {
  std::filesystem::path path;
  tinygltf::Model model;
  int mesh_node = -1;
  std::vector<float> times;
  std::vector<int> parent;  // per node

  // Every element of an accessor as float (float, normalised or plain integer components).
  std::vector<float> read(int index) const {
    if (index < 0 || index >= static_cast<int>(model.accessors.size())) {
      fail(ErrorCode::kBadFormat, kStage, path.string(), "accessor {} does not exist", index);
    }
    const tinygltf::Accessor& a = model.accessors[index];
    const int n = components_of(a.type);
    if (n == 0 || a.bufferView < 0) fail(ErrorCode::kBadFormat, kStage, path.string(), "accessor {} has an unsupported layout", index);
    const tinygltf::BufferView& view = model.bufferViews[a.bufferView];
    const std::vector<unsigned char>& data = model.buffers[view.buffer].data;
    const int size = tinygltf::GetComponentSizeInBytes(a.componentType);
    const size_t stride = view.byteStride ? view.byteStride : static_cast<size_t>(n) * size;
    const size_t begin = view.byteOffset + a.byteOffset;
    if (a.count > 0 && begin + (a.count - 1) * stride + static_cast<size_t>(n) * size > data.size()) {
      fail(ErrorCode::kBadFormat, kStage, path.string(), "accessor {} reads past its buffer", index);
    }
    std::vector<float> out(a.count * n);
    for (size_t i = 0; i < a.count; ++i) {
      const unsigned char* p = data.data() + begin + i * stride;
      for (int c = 0; c < n; ++c) {
        const unsigned char* q = p + static_cast<size_t>(c) * size;
        float v = 0;
        switch (a.componentType) {
          case TINYGLTF_COMPONENT_TYPE_FLOAT: std::memcpy(&v, q, 4); break;
          case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: { uint32_t x; std::memcpy(&x, q, 4); v = static_cast<float>(x); break; }
          case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: { uint16_t x; std::memcpy(&x, q, 2); v = static_cast<float>(x); break; }
          case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: v = static_cast<float>(*q); break;
          default: fail(ErrorCode::kUnsupported, kStage, path.string(), "accessor {}: component type {}", index, a.componentType);
        }
        out[i * n + c] = v;
      }
    }
    return out;
  }

  const tinygltf::Primitive& primitive() const { return model.meshes[model.nodes[mesh_node].mesh].primitives[0]; }

  // Node-local matrices at keyframe k (static TRS/matrix, overridden by the animation's channels).
  std::vector<Eigen::Matrix4f> locals(int k) const {
    const size_t N = model.nodes.size();
    std::vector<Eigen::Vector3f> t(N, Eigen::Vector3f::Zero()), s(N, Eigen::Vector3f::Ones());
    std::vector<Eigen::Quaternionf> r(N, Eigen::Quaternionf::Identity());
    std::vector<bool> has_matrix(N, false);
    for (size_t i = 0; i < N; ++i) {
      const tinygltf::Node& n = model.nodes[i];
      if (n.matrix.size() == 16) has_matrix[i] = true;
      if (n.translation.size() == 3) t[i] = Eigen::Vector3f(n.translation[0], n.translation[1], n.translation[2]);
      if (n.scale.size() == 3) s[i] = Eigen::Vector3f(n.scale[0], n.scale[1], n.scale[2]);
      if (n.rotation.size() == 4) r[i] = Eigen::Quaternionf(n.rotation[3], n.rotation[0], n.rotation[1], n.rotation[2]);
    }
    if (!model.animations.empty()) {
      const tinygltf::Animation& anim = model.animations[0];
      for (const tinygltf::AnimationChannel& ch : anim.channels) {
        const std::vector<float> v = read(anim.samplers[ch.sampler].output);
        const int node = ch.target_node;
        if (ch.target_path == "translation") t[node] = Eigen::Vector3f(v[3 * k], v[3 * k + 1], v[3 * k + 2]);
        if (ch.target_path == "scale") s[node] = Eigen::Vector3f(v[3 * k], v[3 * k + 1], v[3 * k + 2]);
        if (ch.target_path == "rotation") r[node] = Eigen::Quaternionf(v[4 * k + 3], v[4 * k], v[4 * k + 1], v[4 * k + 2]);
      }
    }
    std::vector<Eigen::Matrix4f> out(N);
    for (size_t i = 0; i < N; ++i) {
      Eigen::Matrix4f m = Eigen::Matrix4f::Identity();
      if (has_matrix[i]) {
        for (int c = 0; c < 4; ++c) {
          for (int row = 0; row < 4; ++row) m(row, c) = static_cast<float>(model.nodes[i].matrix[4 * c + row]);
        }
      } else {
        m.topLeftCorner<3, 3>() = r[i].normalized().toRotationMatrix() * s[i].asDiagonal();
        m.topRightCorner<3, 1>() = t[i];
      }
      out[i] = m;
    }
    return out;
  }

  std::vector<Eigen::Matrix4f> worlds(int k) const {
    const std::vector<Eigen::Matrix4f> local = locals(k);
    std::vector<Eigen::Matrix4f> world(local.size());
    std::vector<bool> done(local.size(), false);
    std::function<const Eigen::Matrix4f&(int)> get = [&](int i) -> const Eigen::Matrix4f& {
      if (!done[i]) {
        world[i] = parent[i] < 0 ? local[i] : Eigen::Matrix4f(get(parent[i]) * local[i]);
        done[i] = true;
      }
      return world[i];
    };
    for (size_t i = 0; i < local.size(); ++i) get(static_cast<int>(i));
    return world;
  }
};

GltfPlayback::GltfPlayback(const std::filesystem::path& path) : impl_(std::make_unique<Impl>()) {
  impl_->path = path;
  if (!std::filesystem::exists(path)) fail(ErrorCode::kNotFound, kStage, path.string(), "no such file");
  tinygltf::TinyGLTF loader;
  std::string err, warn;
  if (!loader.LoadBinaryFromFile(&impl_->model, &err, &warn, path.string())) {
    fail(ErrorCode::kBadFormat, kStage, path.string(), "not a readable glTF binary: {}", err);
  }
  const tinygltf::Model& m = impl_->model;
  for (size_t i = 0; i < m.nodes.size(); ++i) {
    if (m.nodes[i].mesh >= 0 && impl_->mesh_node < 0) impl_->mesh_node = static_cast<int>(i);
  }
  if (impl_->mesh_node < 0 || m.meshes[m.nodes[impl_->mesh_node].mesh].primitives.empty()) {
    fail(ErrorCode::kBadFormat, kStage, path.string(), "the file holds no mesh");
  }
  if (impl_->primitive().attributes.count("POSITION") == 0) {
    fail(ErrorCode::kBadFormat, kStage, path.string(), "the mesh has no POSITION attribute");
  }
  impl_->parent.assign(m.nodes.size(), -1);
  for (size_t i = 0; i < m.nodes.size(); ++i) {
    for (int c : m.nodes[i].children) impl_->parent[c] = static_cast<int>(i);
  }
  if (!m.animations.empty() && !m.animations[0].samplers.empty()) {
    impl_->times = impl_->read(m.animations[0].samplers[0].input);
    for (const auto& sampler : m.animations[0].samplers) {
      if (impl_->read(sampler.input).size() != impl_->times.size()) {
        fail(ErrorCode::kUnsupported, kStage, path.string(), "the animation's samplers have different keyframes");
      }
    }
  }
}

GltfPlayback::~GltfPlayback() = default;

int GltfPlayback::num_vertices() const {
  return static_cast<int>(impl_->model.accessors[impl_->primitive().attributes.at("POSITION")].count);
}
int GltfPlayback::num_faces() const {
  const int indices = impl_->primitive().indices;
  return indices < 0 ? num_vertices() / 3 : static_cast<int>(impl_->model.accessors[indices].count / 3);
}
int GltfPlayback::num_morph_targets() const { return static_cast<int>(impl_->primitive().targets.size()); }
bool GltfPlayback::skinned() const { return impl_->model.nodes[impl_->mesh_node].skin >= 0; }
int GltfPlayback::num_joints() const {
  const int skin = impl_->model.nodes[impl_->mesh_node].skin;
  return skin < 0 ? 0 : static_cast<int>(impl_->model.skins[skin].joints.size());
}
const std::vector<float>& GltfPlayback::keyframe_times() const { return impl_->times; }

MatX3i GltfPlayback::faces() const {
  const int indices = impl_->primitive().indices;
  MatX3i f(num_faces(), 3);
  if (indices < 0) {
    for (int i = 0; i < f.rows(); ++i) f.row(i) << 3 * i, 3 * i + 1, 3 * i + 2;
    return f;
  }
  const std::vector<float> v = impl_->read(indices);
  for (int i = 0; i < f.rows(); ++i) {
    for (int c = 0; c < 3; ++c) f(i, c) = static_cast<int>(v[3 * i + c]);
  }
  return f;
}

MatX3f GltfPlayback::positions(int k) const {
  const Impl& d = *impl_;
  if (k < 0 || (k > 0 && k >= static_cast<int>(d.times.size()))) {
    fail(ErrorCode::kBadValue, kStage, d.path.string(), "keyframe {} out of range (the animation has {})", k, d.times.size());
  }
  const tinygltf::Primitive& prim = d.primitive();
  const tinygltf::Node& node = d.model.nodes[d.mesh_node];
  const tinygltf::Mesh& mesh = d.model.meshes[node.mesh];
  const std::vector<float> base = d.read(prim.attributes.at("POSITION"));
  const int V = static_cast<int>(base.size() / 3);
  MatX3f p(V, 3);
  for (int i = 0; i < V; ++i) p.row(i) << base[3 * i], base[3 * i + 1], base[3 * i + 2];
  // Morph weights: from a `weights` channel at keyframe k, else the mesh's defaults.
  std::vector<float> weights(mesh.weights.begin(), mesh.weights.end());
  weights.resize(prim.targets.size(), 0.0f);
  if (!d.model.animations.empty()) {
    const tinygltf::Animation& anim = d.model.animations[0];
    for (const auto& ch : anim.channels) {
      if (ch.target_path != "weights" || ch.target_node != d.mesh_node) continue;
      const std::vector<float> w = d.read(anim.samplers[ch.sampler].output);
      const size_t n = prim.targets.size();
      for (size_t i = 0; i < n; ++i) weights[i] = w[static_cast<size_t>(k) * n + i];
    }
  }
  for (size_t i = 0; i < prim.targets.size(); ++i) {
    if (weights[i] == 0.0f) continue;
    const std::vector<float> delta = d.read(prim.targets[i].at("POSITION"));
    for (int v = 0; v < V; ++v) {
      for (int c = 0; c < 3; ++c) p(v, c) += weights[i] * delta[3 * v + c];
    }
  }
  const std::vector<Eigen::Matrix4f> world = d.worlds(k);
  if (node.skin < 0) {
    const Eigen::Matrix4f& m = world[d.mesh_node];
    for (int v = 0; v < V; ++v) p.row(v) = (m.topLeftCorner<3, 3>() * p.row(v).transpose() + m.topRightCorner<3, 1>()).transpose();
    return p;
  }
  const tinygltf::Skin& skin = d.model.skins[node.skin];
  const std::vector<float> ibm = d.read(skin.inverseBindMatrices);
  std::vector<Eigen::Matrix4f> joint_matrix(skin.joints.size());
  for (size_t j = 0; j < skin.joints.size(); ++j) {
    Eigen::Matrix4f inv;
    for (int c = 0; c < 4; ++c) {
      for (int r = 0; r < 4; ++r) inv(r, c) = ibm[16 * j + 4 * c + r];
    }
    joint_matrix[j] = world[skin.joints[j]] * inv;
  }
  const std::vector<float> joints = d.read(prim.attributes.at("JOINTS_0"));
  const std::vector<float> skin_weights = d.read(prim.attributes.at("WEIGHTS_0"));
  MatX3f out(V, 3);
  for (int v = 0; v < V; ++v) {
    Eigen::Matrix4f m = Eigen::Matrix4f::Zero();
    for (int i = 0; i < 4; ++i) m += skin_weights[4 * v + i] * joint_matrix[static_cast<size_t>(joints[4 * v + i])];
    out.row(v) = (m.topLeftCorner<3, 3>() * p.row(v).transpose() + m.topRightCorner<3, 1>()).transpose();
  }
  return out;
}

}  // namespace atu::io
