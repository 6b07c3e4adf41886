#include "atu/body/skinning_weights.h"

#include <algorithm>

#include "atu/core/parallel.h"
#include "atu/geometry/edge_topology.h"

namespace atu::body {

MatXf smooth_skinning_weights(const MatXf& weights, const std::vector<int>& parents, const MatX3i& faces,
                              int iterations, int max_influences) {
  const Eigen::Index nv = weights.rows(), nj = weights.cols();
  const geometry::VertexAdjacency ring = geometry::vertex_adjacency(faces, static_cast<int>(nv));
  MatXf allowed = (weights.array() > 0).cast<float>();
  for (Eigen::Index v = 0; v < nv; ++v) {
    Eigen::Index dominant;
    weights.row(v).maxCoeff(&dominant);
    if (parents[dominant] >= 0) allowed(v, parents[dominant]) = 1;
    for (Eigen::Index c = 0; c < nj; ++c) {
      if (parents[c] == dominant) allowed(v, c) = 1;
    }
  }
  MatXf w = weights, next(nv, nj);
  for (int it = 0; it < iterations; ++it) {
    parallel_for(0, nv, 1024, [&](int64_t b, int64_t e) {
      for (int64_t v = b; v < e; ++v) {
        const int first = ring.offsets[v], last = ring.offsets[v + 1];
        Eigen::RowVectorXf value = w.row(v);
        if (last > first) {
          Eigen::RowVectorXf mean = Eigen::RowVectorXf::Zero(nj);
          for (int n = first; n < last; ++n) mean += w.row(ring.neighbors[n]);
          value = 0.5f * value + 0.5f * mean / static_cast<float>(last - first);
        }
        value = value.cwiseProduct(allowed.row(v));
        next.row(v) = value / value.sum();
      }
    });
    w.swap(next);
  }
  for (Eigen::Index v = 0; v < nv; ++v) {
    std::vector<std::pair<float, int>> entries;
    for (Eigen::Index j = 0; j < nj; ++j) {
      if (w(v, j) > 0) entries.emplace_back(w(v, j), static_cast<int>(j));
    }
    std::sort(entries.rbegin(), entries.rend());
    w.row(v).setZero();
    float sum = 0;
    for (size_t i = 0; i < entries.size() && static_cast<int>(i) < max_influences; ++i) {
      if (i > 0 && entries[i].first < 0.01f) break;
      w(v, entries[i].second) = entries[i].first;
      sum += entries[i].first;
    }
    w.row(v) /= sum;
  }
  return w;
}

}  // namespace atu::body
