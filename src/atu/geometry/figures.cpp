#include "atu/geometry/figures.h"

#include <algorithm>
#include <numeric>

#include <Eigen/Geometry>

#include "atu/geometry/edge_topology.h"

namespace atu::geometry {
namespace {

int find_root(std::vector<int>& parent, int i) {
  while (parent[i] != i) i = parent[i] = parent[parent[i]];
  return i;
}

}  // namespace

std::vector<Figure> separate_figures(const MatX3f& vertices, const MatX3i& faces, float min_height_fraction) {
  Eigen::VectorXi face_component;
  const int components = connected_components(faces, static_cast<int>(vertices.rows()), &face_component);
  std::vector<Eigen::AlignedBox3f> boxes(static_cast<size_t>(components));
  std::vector<int> vertex_component(static_cast<size_t>(vertices.rows()), -1);
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int v = faces(f, k);
      vertex_component[v] = face_component[f];
      boxes[face_component[f]].extend(vertices.row(v).transpose());
    }
  }
  // Components whose boxes overlap (grown by 1% of the whole extent) are one figure.
  Eigen::AlignedBox3f all;
  for (const auto& b : boxes) all.extend(b);
  const float margin = 0.01f * all.sizes().maxCoeff();
  std::vector<int> parent(static_cast<size_t>(components));
  std::iota(parent.begin(), parent.end(), 0);
  for (int a = 0; a < components; ++a) {
    Eigen::AlignedBox3f grown = boxes[a];
    grown.min().array() -= margin;
    grown.max().array() += margin;
    for (int b = a + 1; b < components; ++b) {
      if (grown.intersects(boxes[b])) parent[find_root(parent, a)] = find_root(parent, b);
    }
  }
  std::vector<Figure> groups(static_cast<size_t>(components));
  std::vector<Eigen::AlignedBox3f> group_boxes(static_cast<size_t>(components));
  for (Eigen::Index v = 0; v < vertices.rows(); ++v) {
    if (vertex_component[v] < 0) continue;
    const int g = find_root(parent, vertex_component[v]);
    groups[g].vertices.push_back(static_cast<int>(v));
    group_boxes[g].extend(vertices.row(v).transpose());
  }
  float tallest = 0;
  for (int g = 0; g < components; ++g) {
    if (groups[g].vertices.empty()) continue;
    groups[g].height = group_boxes[g].sizes().y();
    tallest = std::max(tallest, groups[g].height);
  }
  std::vector<Figure> figures;
  for (Figure& g : groups) {
    if (!g.vertices.empty() && g.height >= min_height_fraction * tallest) figures.push_back(std::move(g));
  }
  std::sort(figures.begin(), figures.end(), [](const Figure& a, const Figure& b) { return a.vertices.size() > b.vertices.size(); });
  return figures;
}

}  // namespace atu::geometry
