#include "atu/body/test_models.h"

#include <functional>
#include <numeric>
#include <random>

#include "atu/geometry/primitives.h"
#include "atu/io/npy.h"

namespace atu::body::testing {

BodyModelData chain_model(int joints, int shapes, bool pose_correctives, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> normal(0.0f, 0.01f);
  BodyModelData m;
  m.name = "chain";
  m.source = "test";
  geometry::TriangleMesh mesh;
  for (int j = 0; j < joints; ++j) {
    geometry::TriangleMesh box = geometry::make_uv_sphere({0, j + 0.5f, 0}, 0.4f, 4, 6);
    mesh = j == 0 ? box : geometry::concatenate(mesh, box);
  }
  m.template_vertices = mesh.vertices;
  m.faces = mesh.faces;
  const int v = mesh.num_vertices();
  for (int j = 0; j < joints; ++j) {
    m.parents.push_back(j - 1);
    m.joint_names.push_back("joint_" + std::to_string(j));
  }
  m.joint_regressor = MatXf::Zero(joints, v);
  m.skinning_weights = MatXf::Zero(v, joints);
  for (int i = 0; i < v; ++i) {
    const float y = m.template_vertices(i, 1);
    const int j = std::min(joints - 1, std::max(0, static_cast<int>(std::floor(y))));
    const float t = y - j;  // blend with the parent near the bottom of each segment
    if (j > 0 && t < 0.3f) {
      m.skinning_weights(i, j) = 0.5f + t / 0.6f;
      m.skinning_weights(i, j - 1) = 1 - m.skinning_weights(i, j);
    } else {
      m.skinning_weights(i, j) = 1;
    }
  }
  // Joint j: mean of the vertices of sphere j shifted to its bottom (y = j).
  const int per = v / joints;
  for (int j = 0; j < joints; ++j) {
    for (int i = 0; i < per; ++i) m.joint_regressor(j, j * per + i) = 1.0f / per;
  }
  m.shape_directions = MatXf::Zero(3 * v, shapes);
  for (int k = 0; k < shapes; ++k) {
    for (int i = 0; i < 3 * v; ++i) m.shape_directions(i, k) = normal(rng);
  }
  if (pose_correctives) {
    m.pose_correctives = MatXf::Zero(3 * v, 9 * (joints - 1));
    for (int i = 0; i < m.pose_correctives.size(); ++i) m.pose_correctives.data()[i] = 0.1f * normal(rng);
  }
  return m;
}

// Writes m in the official key layout; fortran: store arrays column-major as float64 with
// int64 faces (chumpy-converted files), otherwise C order float32 with uint32 faces and the
// root's parent as 4294967295.
void write_smpl_npz(const std::filesystem::path& path, const BodyModelData& m, bool fortran, const std::string& drop,
                    bool nan, bool bad_shape) {
  const int64_t v = m.num_vertices(), j = m.num_joints(), s = m.num_shapes(), p = m.pose_correctives.cols();
  auto pack = [&](const float* data, std::vector<int64_t> shape) {
    // data is C order for `shape`; produce the requested layout and dtype.
    const int64_t n = std::accumulate(shape.begin(), shape.end(), int64_t{1}, std::multiplies<int64_t>());
    std::vector<double> values(data, data + n);
    if (nan) values[n / 2] = std::nan("");
    if (!fortran) return io::make_array(shape, std::vector<float>(values.begin(), values.end()));
    std::vector<double> f(values.size());
    std::vector<int64_t> index(shape.size(), 0);
    for (int64_t i = 0; i < n; ++i) {
      int64_t offset = 0, stride = 1;
      for (size_t k = 0; k < shape.size(); ++k) {
        offset += index[k] * stride;
        stride *= shape[k];
      }
      f[offset] = values[i];
      for (size_t k = shape.size(); k-- > 0;) {
        if (++index[k] < shape[k]) break;
        index[k] = 0;
      }
    }
    io::NpyArray a = io::make_array(shape, f);
    a.fortran_order = true;
    return a;
  };
  io::NpzArchive npz;
  npz["v_template"] = pack(m.template_vertices.data(), {v, bad_shape ? 2 : 3});
  npz["J_regressor"] = pack(m.joint_regressor.data(), {j, v});
  npz["weights"] = pack(m.skinning_weights.data(), {v, j});
  npz["shapedirs"] = pack(m.shape_directions.data(), {v, 3, s});
  npz["posedirs"] = pack(m.pose_correctives.data(), {v, 3, p});
  if (fortran) {
    npz["f"] = io::make_array({m.faces.rows(), 3}, std::vector<int64_t>(m.faces.data(), m.faces.data() + m.faces.size()));
    std::vector<int64_t> tree(static_cast<size_t>(2 * j));
    for (int64_t k = 0; k < j; ++k) {
      tree[k] = m.parents[k];
      tree[j + k] = k;
    }
    npz["kintree_table"] = io::make_array({2, j}, tree);
  } else {
    std::vector<uint32_t> faces(m.faces.data(), m.faces.data() + m.faces.size());
    io::NpyArray f;
    f.shape = {m.faces.rows(), 3};
    f.dtype = io::DType::kUInt32;
    f.item_size = 4;
    f.bytes.assign(reinterpret_cast<const char*>(faces.data()), faces.size() * 4);
    npz["f"] = f;
    io::NpyArray tree;
    tree.shape = {2, j};
    tree.dtype = io::DType::kUInt32;
    tree.item_size = 4;
    std::vector<uint32_t> t(static_cast<size_t>(2 * j));
    for (int64_t k = 0; k < j; ++k) {
      t[k] = m.parents[k] < 0 ? 4294967295u : static_cast<uint32_t>(m.parents[k]);
      t[j + k] = static_cast<uint32_t>(k);
    }
    tree.bytes.assign(reinterpret_cast<const char*>(t.data()), t.size() * 4);
    npz["kintree_table"] = tree;
  }
  if (!drop.empty()) npz.erase(drop);
  io::write_npz(path, npz);
}

}  // namespace atu::body::testing
