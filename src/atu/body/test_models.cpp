#include "atu/body/test_models.h"

#include <random>

#include "atu/geometry/primitives.h"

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

}  // namespace atu::body::testing
