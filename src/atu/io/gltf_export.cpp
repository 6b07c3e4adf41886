#include "atu/io/gltf_export.h"

#include "atu/io/tinygltf_config.h"
#include <tiny_gltf.h>

#include <cmath>
#include <cstring>
#include <sstream>

#include "atu/core/atomic_file.h"
#include "atu/core/error.h"

namespace atu::io {
namespace {

constexpr const char* kStage = "glTF export";

// Appends raw bytes to the single buffer as a new buffer view (4-byte aligned); returns its index.
int add_view(tinygltf::Model& m, const void* data, size_t bytes, int target) {
  std::vector<unsigned char>& buffer = m.buffers[0].data;
  while (buffer.size() % 4 != 0) buffer.push_back(0);
  tinygltf::BufferView view;
  view.buffer = 0;
  view.byteOffset = buffer.size();
  view.byteLength = bytes;
  if (target != 0) view.target = target;
  const auto* p = static_cast<const unsigned char*>(data);
  buffer.insert(buffer.end(), p, p + bytes);
  m.bufferViews.push_back(view);
  return static_cast<int>(m.bufferViews.size()) - 1;
}

int add_accessor(tinygltf::Model& m, int view, int component, int type, size_t count, std::vector<double> min = {},
                 std::vector<double> max = {}) {
  tinygltf::Accessor a;
  a.bufferView = view;
  a.componentType = component;
  a.type = type;
  a.count = count;
  a.minValues = std::move(min);
  a.maxValues = std::move(max);
  m.accessors.push_back(a);
  return static_cast<int>(m.accessors.size()) - 1;
}

// (N,3) floats with their bounds (glTF requires min/max on POSITION accessors, morph targets included).
int add_vec3(tinygltf::Model& m, const std::vector<float>& xyz, int target) {
  std::vector<double> lo(3, 0.0), hi(3, 0.0);
  const size_t n = xyz.size() / 3;
  for (int c = 0; c < 3; ++c) {
    lo[c] = hi[c] = n ? xyz[c] : 0.0;
    for (size_t i = 0; i < n; ++i) {
      lo[c] = std::min(lo[c], static_cast<double>(xyz[3 * i + c]));
      hi[c] = std::max(hi[c], static_cast<double>(xyz[3 * i + c]));
    }
  }
  const int view = add_view(m, xyz.data(), xyz.size() * sizeof(float), TINYGLTF_TARGET_ARRAY_BUFFER);
  return add_accessor(m, view, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, n, lo, hi);
}

int add_floats(tinygltf::Model& m, const std::vector<float>& values, int type, size_t count, bool bounds) {
  const int view = add_view(m, values.data(), values.size() * sizeof(float), 0);
  std::vector<double> lo, hi;
  if (bounds && !values.empty()) {
    lo = {*std::min_element(values.begin(), values.end())};
    hi = {*std::max_element(values.begin(), values.end())};
  }
  return add_accessor(m, view, TINYGLTF_COMPONENT_TYPE_FLOAT, type, count, lo, hi);
}

std::vector<float> flatten(const MatX3f& v) {
  std::vector<float> out(static_cast<size_t>(v.rows()) * 3);
  for (Eigen::Index i = 0; i < v.rows(); ++i) {
    for (int c = 0; c < 3; ++c) out[3 * i + c] = v(i, c);
  }
  return out;
}

void check_faces(const MatX3i& faces, Eigen::Index vertices, const std::filesystem::path& path) {
  if (faces.rows() == 0) fail(ErrorCode::kBadValue, kStage, path.string(), "the mesh has no faces");
  if (faces.minCoeff() < 0 || faces.maxCoeff() >= vertices) {
    fail(ErrorCode::kBadValue, kStage, path.string(), "face indices must lie in [0, {})", vertices);
  }
}

void check_finite(const MatX3f& v, const std::filesystem::path& path, const std::string& what) {
  if (!v.allFinite()) fail(ErrorCode::kBadValue, kStage, path.string(), "{} holds NaN or infinite values", what);
}

// Starts a model with one buffer, one scene, and the mesh's index accessor.
tinygltf::Model new_model(const MatX3i& faces) {
  tinygltf::Model m;
  m.asset.version = "2.0";
  m.asset.generator = "atu";
  m.buffers.resize(1);
  m.scenes.resize(1);
  m.defaultScene = 0;
  std::vector<uint32_t> indices(static_cast<size_t>(faces.rows()) * 3);
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    for (int c = 0; c < 3; ++c) indices[3 * f + c] = static_cast<uint32_t>(faces(f, c));
  }
  const int view = add_view(m, indices.data(), indices.size() * sizeof(uint32_t), TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
  add_accessor(m, view, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR, indices.size());
  tinygltf::Material material;
  material.name = "atu_grey";
  material.pbrMetallicRoughness.baseColorFactor = {0.8, 0.8, 0.8, 1.0};
  material.pbrMetallicRoughness.metallicFactor = 0.0;
  material.pbrMetallicRoughness.roughnessFactor = 0.8;
  material.doubleSided = true;
  m.materials.push_back(material);
  return m;
}

std::vector<float> frame_times(int frames, double fps) {
  std::vector<float> times(frames);
  for (int k = 0; k < frames; ++k) times[k] = static_cast<float>(k / fps);
  return times;
}

// Serialised in memory, then written atomically (write_file_atomic reports a full disk).
void save(const tinygltf::Model& m, const std::filesystem::path& path) {
  std::ostringstream bytes;
  tinygltf::TinyGLTF writer;
  if (!writer.WriteGltfSceneToStream(&m, bytes, false, true)) {  // prettyPrint, writeBinary
    fail(ErrorCode::kInternal, kStage, path.string(), "tinygltf could not serialise the model");
  }
  write_file_atomic(path, bytes.str(), kStage);
}

Eigen::Matrix4f trs(const Eigen::Vector3f& t, const Eigen::Quaternionf& r, float s) {
  Eigen::Matrix4f m = Eigen::Matrix4f::Identity();
  m.topLeftCorner<3, 3>() = r.normalized().toRotationMatrix() * s;
  m.topRightCorner<3, 1>() = t;
  return m;
}

// world_from_joint for every joint of frame k, as a viewer composes the node hierarchy.
std::vector<Eigen::Matrix4f> joint_worlds(const SkinnedAnimation& a, int k) {
  const size_t J = a.parents.size();
  std::vector<Eigen::Matrix4f> world(J);
  const Eigen::Matrix4f body = a.scene_from_world * trs(a.root_translation[k], a.root_rotation[k], a.root_scale);
  for (size_t j = 0; j < J; ++j) {
    const Eigen::Vector3f offset = a.joint_offsets.row(static_cast<Eigen::Index>(j)).transpose();
    const Eigen::Matrix4f local = trs(offset, a.joint_rotation[k][j], 1.0f);
    world[j] = (a.parents[j] < 0 ? body : world[a.parents[j]]) * local;
  }
  return world;
}

void check_skinned(const SkinnedAnimation& a, const std::filesystem::path& path) {
  const auto V = a.vertices.rows();
  const size_t J = a.parents.size();
  const size_t T = a.root_translation.size();
  check_finite(a.vertices, path, "the bind-pose vertices");
  check_faces(a.faces, V, path);
  if (J == 0 || a.joint_names.size() != J || static_cast<size_t>(a.joint_offsets.rows()) != J) {
    fail(ErrorCode::kBadValue, kStage, path.string(), "the skeleton needs names, parents and offsets for each of its joints");
  }
  for (size_t j = 0; j < J; ++j) {
    if ((j == 0) != (a.parents[j] < 0) || a.parents[j] >= static_cast<int>(j)) {
      fail(ErrorCode::kBadValue, kStage, path.string(), "joint {} has parent {}: parents must precede children, one root",
           j, a.parents[j]);
    }
  }
  if (a.joints.rows() != V || a.weights.rows() != V) {
    fail(ErrorCode::kBadValue, kStage, path.string(), "skin joints/weights have {}/{} rows for {} vertices", a.joints.rows(),
         a.weights.rows(), V);
  }
  if (a.joints.size() > 0 && (a.joints.minCoeff() < 0 || a.joints.maxCoeff() >= static_cast<int>(J))) {
    fail(ErrorCode::kBadValue, kStage, path.string(), "skin joint indices must lie in [0, {})", J);
  }
  if (T == 0 || a.root_rotation.size() != T || a.joint_rotation.size() != T) {
    fail(ErrorCode::kBadValue, kStage, path.string(), "the animation needs a root translation, rotation and joint rotations for "
         "each frame");
  }
  for (const auto& frame : a.joint_rotation) {
    if (frame.size() != J) fail(ErrorCode::kBadValue, kStage, path.string(), "a frame has {} joint rotations, not {}", frame.size(), J);
  }
  if (!(a.fps > 0)) fail(ErrorCode::kBadValue, kStage, path.string(), "fps must be positive");
}

}  // namespace

void write_morph_animation_glb(const std::filesystem::path& path, const MorphAnimation& a) {
  if (a.frames.empty()) fail(ErrorCode::kBadValue, kStage, path.string(), "the animation has no frames");
  if (!(a.fps > 0)) fail(ErrorCode::kBadValue, kStage, path.string(), "fps must be positive");
  const MatX3f& base = a.frames[0];
  const int T = static_cast<int>(a.frames.size());
  for (int k = 0; k < T; ++k) {
    if (a.frames[k].rows() != base.rows()) {
      fail(ErrorCode::kBadValue, kStage, path.string(), "frame {} has {} vertices, frame 0 has {}", k, a.frames[k].rows(),
           base.rows());
    }
    check_finite(a.frames[k], path, fmt::format("frame {}", k));
  }
  check_faces(a.faces, base.rows(), path);

  tinygltf::Model m = new_model(a.faces);
  tinygltf::Primitive primitive;
  primitive.mode = TINYGLTF_MODE_TRIANGLES;
  primitive.indices = 0;
  primitive.material = 0;
  primitive.attributes["POSITION"] = add_vec3(m, flatten(base), TINYGLTF_TARGET_ARRAY_BUFFER);
  tinygltf::Mesh mesh;
  mesh.name = a.name;
  std::vector<tinygltf::Value> target_names;
  for (int k = 0; k < T; ++k) {
    const MatX3f delta = a.frames[k] - base;
    primitive.targets.push_back({{"POSITION", add_vec3(m, flatten(delta), TINYGLTF_TARGET_ARRAY_BUFFER)}});
    target_names.emplace_back(fmt::format("frame_{:04d}", k));
    mesh.weights.push_back(k == 0 ? 1.0 : 0.0);
  }
  mesh.primitives.push_back(primitive);
  // Importers (Blender, three.js) name shape keys from extras.targetNames.
  tinygltf::Value::Object extras;
  extras["targetNames"] = tinygltf::Value(target_names);
  mesh.extras = tinygltf::Value(extras);
  m.meshes.push_back(mesh);

  tinygltf::Node node;
  node.name = a.name;
  node.mesh = 0;
  m.nodes.push_back(node);
  m.scenes[0].nodes.push_back(0);

  // Keyframe k: weight 1 on target k, 0 elsewhere.
  std::vector<float> weights(static_cast<size_t>(T) * T, 0.0f);
  for (int k = 0; k < T; ++k) weights[static_cast<size_t>(k) * T + k] = 1.0f;
  tinygltf::AnimationSampler sampler;
  sampler.input = add_floats(m, frame_times(T, a.fps), TINYGLTF_TYPE_SCALAR, T, true);
  sampler.output = add_floats(m, weights, TINYGLTF_TYPE_SCALAR, weights.size(), false);
  sampler.interpolation = "LINEAR";
  tinygltf::Animation animation;
  animation.name = a.name;
  animation.samplers.push_back(sampler);
  tinygltf::AnimationChannel channel;
  channel.sampler = 0;
  channel.target_node = 0;
  channel.target_path = "weights";
  animation.channels.push_back(channel);
  m.animations.push_back(animation);
  save(m, path);
}

MatX3f skinned_positions(const SkinnedAnimation& a, int frame) {
  const std::vector<Eigen::Matrix4f> bind = joint_worlds(a, 0), now = joint_worlds(a, frame);
  std::vector<Eigen::Matrix4f> skin(bind.size());
  for (size_t j = 0; j < bind.size(); ++j) skin[j] = now[j] * bind[j].inverse();
  MatX3f out(a.vertices.rows(), 3);
  for (Eigen::Index v = 0; v < a.vertices.rows(); ++v) {
    Eigen::Matrix4f m = Eigen::Matrix4f::Zero();
    for (int i = 0; i < 4; ++i) m += a.weights(v, i) * skin[a.joints(v, i)];
    out.row(v) = (m.topLeftCorner<3, 3>() * a.vertices.row(v).transpose() + m.topRightCorner<3, 1>()).transpose();
  }
  return out;
}

void write_skinned_animation_glb(const std::filesystem::path& path, const SkinnedAnimation& a) {
  check_skinned(a, path);
  const int J = static_cast<int>(a.parents.size());
  const int T = static_cast<int>(a.root_translation.size());
  tinygltf::Model m = new_model(a.faces);

  // Nodes: 0 scene root (constant matrix), 1 body (animated TRS), 2.. joints, last the mesh.
  tinygltf::Node root;
  root.name = a.name + "_root";
  root.matrix.assign(16, 0.0);
  for (int c = 0; c < 4; ++c) {
    for (int r = 0; r < 4; ++r) root.matrix[4 * c + r] = a.scene_from_world(r, c);  // column-major
  }
  root.children.push_back(1);
  m.nodes.push_back(root);
  tinygltf::Node body;
  body.name = a.name + "_body";
  m.nodes.push_back(body);
  auto set_trs = [](tinygltf::Node& n, const Eigen::Vector3f& t, const Eigen::Quaternionf& q, float s) {
    n.translation = {t.x(), t.y(), t.z()};
    n.rotation = {q.x(), q.y(), q.z(), q.w()};
    if (s != 1.0f) n.scale = {s, s, s};
  };
  set_trs(m.nodes[1], a.root_translation[0], a.root_rotation[0].normalized(), a.root_scale);
  for (int j = 0; j < J; ++j) {
    tinygltf::Node joint;
    joint.name = a.joint_names[j];
    set_trs(joint, a.joint_offsets.row(j).transpose(), a.joint_rotation[0][j].normalized(), 1.0f);
    m.nodes.push_back(joint);
    const int parent_node = a.parents[j] < 0 ? 1 : 2 + a.parents[j];
    m.nodes[parent_node].children.push_back(2 + j);
  }

  tinygltf::Primitive primitive;
  primitive.mode = TINYGLTF_MODE_TRIANGLES;
  primitive.indices = 0;
  primitive.material = 0;
  primitive.attributes["POSITION"] = add_vec3(m, flatten(a.vertices), TINYGLTF_TARGET_ARRAY_BUFFER);
  std::vector<uint16_t> joints(static_cast<size_t>(a.joints.size()));
  std::vector<float> weights(static_cast<size_t>(a.weights.size()));
  for (Eigen::Index v = 0; v < a.joints.rows(); ++v) {
    const float sum = a.weights.row(v).sum();
    for (int i = 0; i < 4; ++i) {
      weights[4 * v + i] = sum > 0 ? a.weights(v, i) / sum : (i == 0 ? 1.0f : 0.0f);
      // The validator asks unused slots to name joint 0.
      joints[4 * v + i] = weights[4 * v + i] > 0 ? static_cast<uint16_t>(a.joints(v, i)) : 0;
    }
  }
  const int joint_view = add_view(m, joints.data(), joints.size() * sizeof(uint16_t), TINYGLTF_TARGET_ARRAY_BUFFER);
  primitive.attributes["JOINTS_0"] =
      add_accessor(m, joint_view, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, TINYGLTF_TYPE_VEC4, a.joints.rows());
  const int weight_view = add_view(m, weights.data(), weights.size() * sizeof(float), TINYGLTF_TARGET_ARRAY_BUFFER);
  primitive.attributes["WEIGHTS_0"] =
      add_accessor(m, weight_view, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC4, a.weights.rows());
  tinygltf::Mesh mesh;
  mesh.name = a.name;
  mesh.primitives.push_back(primitive);
  m.meshes.push_back(mesh);

  // Inverse bind matrices of frame 0: frame 0 reproduces the bind-pose vertices.
  const std::vector<Eigen::Matrix4f> bind = joint_worlds(a, 0);
  std::vector<float> ibm(static_cast<size_t>(J) * 16);
  for (int j = 0; j < J; ++j) {
    const Eigen::Matrix4f inv = bind[j].inverse();
    for (int c = 0; c < 4; ++c) {
      for (int r = 0; r < 4; ++r) ibm[16 * j + 4 * c + r] = inv(r, c);
    }
  }
  tinygltf::Skin skin;
  skin.name = a.name + "_skeleton";
  skin.inverseBindMatrices = add_floats(m, ibm, TINYGLTF_TYPE_MAT4, J, false);
  skin.skeleton = 1;
  for (int j = 0; j < J; ++j) skin.joints.push_back(2 + j);
  m.skins.push_back(skin);

  tinygltf::Node mesh_node;
  mesh_node.name = a.name;
  mesh_node.mesh = 0;
  mesh_node.skin = 0;
  m.nodes.push_back(mesh_node);
  m.scenes[0].nodes = {0, static_cast<int>(m.nodes.size()) - 1};

  // Channels: body translation and rotation, each joint's rotation (quaternions kept in one
  // hemisphere frame to frame so linear interpolation takes the short way).
  tinygltf::Animation animation;
  animation.name = a.name;
  const int times = add_floats(m, frame_times(T, a.fps), TINYGLTF_TYPE_SCALAR, T, true);
  auto add_channel = [&](int node, const std::string& what, const std::vector<float>& values, int type) {
    tinygltf::AnimationSampler sampler;
    sampler.input = times;
    sampler.output = add_floats(m, values, type, T, false);
    sampler.interpolation = "LINEAR";
    animation.samplers.push_back(sampler);
    tinygltf::AnimationChannel channel;
    channel.sampler = static_cast<int>(animation.samplers.size()) - 1;
    channel.target_node = node;
    channel.target_path = what;
    animation.channels.push_back(channel);
  };
  auto quaternion_track = [&](auto&& rotation_of) {
    std::vector<float> q(static_cast<size_t>(T) * 4);
    Eigen::Quaternionf previous = Eigen::Quaternionf::Identity();
    for (int k = 0; k < T; ++k) {
      Eigen::Quaternionf r = rotation_of(k);
      if (!r.coeffs().allFinite() || r.norm() < 1e-6f) {
        fail(ErrorCode::kBadValue, kStage, path.string(), "frame {}: a rotation is not a finite, non-zero quaternion", k);
      }
      r.normalize();
      if (k > 0 && previous.dot(r) < 0) r.coeffs() = -r.coeffs();
      previous = r;
      q[4 * k] = r.x();
      q[4 * k + 1] = r.y();
      q[4 * k + 2] = r.z();
      q[4 * k + 3] = r.w();
    }
    return q;
  };
  std::vector<float> translation(static_cast<size_t>(T) * 3);
  for (int k = 0; k < T; ++k) {
    if (!a.root_translation[k].allFinite()) fail(ErrorCode::kBadValue, kStage, path.string(), "frame {}: translation not finite", k);
    for (int c = 0; c < 3; ++c) translation[3 * k + c] = a.root_translation[k][c];
  }
  add_channel(1, "translation", translation, TINYGLTF_TYPE_VEC3);
  add_channel(1, "rotation", quaternion_track([&](int k) { return a.root_rotation[k]; }), TINYGLTF_TYPE_VEC4);
  for (int j = 0; j < J; ++j) {
    add_channel(2 + j, "rotation", quaternion_track([&](int k) { return a.joint_rotation[k][j]; }), TINYGLTF_TYPE_VEC4);
  }
  m.animations.push_back(animation);
  save(m, path);
}

}  // namespace atu::io
