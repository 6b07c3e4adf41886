#include "atu/geometry/point_index.h"

#include <nanoflann.hpp>

namespace atu::geometry {

struct PointIndex::Tree {
  using Adaptor = nanoflann::KDTreeEigenMatrixAdaptor<MatX3f, 3, nanoflann::metric_L2_Simple, true>;
  explicit Tree(const MatX3f& points) : adaptor(3, std::cref(points), 16) { adaptor.index->buildIndex(); }
  Adaptor adaptor;
};

PointIndex::PointIndex(MatX3f points) : points_(std::move(points)), tree_(std::make_unique<Tree>(points_)) {}

PointIndex::~PointIndex() = default;

int PointIndex::nearest(const Eigen::Vector3f& query, float* squared_distance) const {
  Eigen::Index index = -1;
  float d = 0;
  tree_->adaptor.query(query.data(), 1, &index, &d);
  if (squared_distance) *squared_distance = d;
  return static_cast<int>(index);
}

std::vector<int> PointIndex::k_nearest(const Eigen::Vector3f& query, int k) const {
  k = std::min(k, size());
  std::vector<Eigen::Index> index(static_cast<size_t>(k));
  std::vector<float> d(static_cast<size_t>(k));
  nanoflann::KNNResultSet<float, Eigen::Index> result(static_cast<size_t>(k));
  result.init(index.data(), d.data());
  tree_->adaptor.index->findNeighbors(result, query.data(), nanoflann::SearchParams());
  return std::vector<int>(index.begin(), index.begin() + static_cast<long>(result.size()));
}

std::vector<int> PointIndex::within(const Eigen::Vector3f& query, float radius) const {
  std::vector<std::pair<Eigen::Index, float>> matches;
  nanoflann::SearchParams params;
  params.sorted = false;
  tree_->adaptor.index->radiusSearch(query.data(), radius * radius, matches, params);
  std::vector<int> out;
  out.reserve(matches.size());
  for (const auto& m : matches) out.push_back(static_cast<int>(m.first));
  return out;
}

}  // namespace atu::geometry
