#include "atu/fit/tracking_losses.h"

#include <set>
#include <utility>
#include <vector>

namespace atu::fit {

torch::Tensor geman_mcclure_landmarks(const torch::Tensor& projected, const torch::Tensor& observed,
                                      const torch::Tensor& confidence, double image_height, double sigma) {
  const torch::Tensor r2 = (projected - observed).pow(2).sum(-1) / (image_height * image_height);
  const torch::Tensor rho = r2 / (r2 + sigma * sigma);
  const torch::Tensor total = confidence.sum();
  if (total.item<double>() <= 0) return (projected * 0).sum();  // keeps the graph, no NaN
  return (rho * confidence).sum() / total;
}

torch::Tensor geman_mcclure_centred_3d(const torch::Tensor& model, const torch::Tensor& observed,
                                       const torch::Tensor& confidence, int64_t left_hip, int64_t right_hip, double sigma,
                                       double dead_zone, const torch::Tensor& point_zones) {
  const auto centred = [&](const torch::Tensor& x) {
    return x - 0.5 * (x.select(1, left_hip) + x.select(1, right_hip)).unsqueeze(1);
  };
  torch::Tensor r2 = (centred(model) - centred(observed)).pow(2).sum(-1);
  // The clamp keeps sqrt's gradient finite at r = 0 (inside the zone, where none flows).
  const auto beyond = [&](const auto& zone) { return (r2.clamp_min(1e-12).sqrt() - zone).clamp_min(0).pow(2); };
  if (point_zones.defined()) {
    r2 = beyond(point_zones.to(r2.scalar_type()).view({1, -1}));
  } else if (dead_zone > 0) {
    r2 = beyond(dead_zone);
  }
  const torch::Tensor rho = r2 / (r2 + sigma * sigma);
  const torch::Tensor total = confidence.sum();
  if (total.item<double>() <= 0) return (model * 0).sum();
  return (rho * confidence).sum() / total;
}

torch::Tensor angle_beyond_zone(const torch::Tensor& angle, const torch::Tensor& target, const torch::Tensor& confidence,
                                double zone, double sigma) {
  const torch::Tensor d = angle - target.to(angle.scalar_type());
  const torch::Tensor wrapped = torch::atan2(torch::sin(d), torch::cos(d));
  torch::Tensor excess = (wrapped.abs() - zone).clamp_min(0).pow(2);
  if (sigma > 0) excess = excess / (excess + sigma * sigma);
  const torch::Tensor c = confidence.to(angle.scalar_type());
  const torch::Tensor total = c.sum();
  if (total.item<double>() <= 0) return (angle * 0).sum();
  return (excess * c).sum() / total;
}

torch::Tensor floor_penetration(const torch::Tensor& points, double floor, double height, double tolerance, int64_t up_axis) {
  const torch::Tensor below = ((floor - points.select(-1, up_axis)) / height - tolerance).clamp_min(0);
  return below.pow(2).mean();
}

torch::Tensor weighted_displacement(const torch::Tensor& points, const torch::Tensor& still, double height) {
  if (points.size(0) < 2) return (points * 0).sum();
  const torch::Tensor step = (points.slice(0, 1) - points.slice(0, 0, -1)) / height;  // (B-1,K,3)
  return (still.to(points.scalar_type()) * step.pow(2).sum(-1)).mean();
}

torch::Tensor silhouette_bce(const torch::Tensor& alpha, const torch::Tensor& target) {
  const torch::Tensor a = alpha.clamp(1e-4, 1 - 1e-4);
  return -(target * a.log() + (1 - target) * (1 - a).log()).mean();
}

torch::Tensor silhouette_mismatch(const torch::Tensor& soft, const torch::Tensor& hard, const torch::Tensor& target) {
  const torch::Tensor a = soft - soft.detach() + hard.to(soft.scalar_type());  // straight through
  return (a - target).pow(2).mean();
}

torch::Tensor temporal_difference(const torch::Tensor& x) {
  if (x.size(0) < 2) return (x * 0).sum();
  return (x.slice(0, 1) - x.slice(0, 0, -1)).pow(2).mean();
}

torch::Tensor temporal_acceleration(const torch::Tensor& x) {
  if (x.size(0) < 3) return (x * 0).sum();
  return (x.slice(0, 2) - 2 * x.slice(0, 1, -1) + x.slice(0, 0, -2)).pow(2).mean();
}

torch::Tensor polar_rotation(const torch::Tensor& m, int iterations) {
  torch::Tensor x = m / m.pow(2).sum({-2, -1}, true).sqrt().clamp_min(1e-12) * std::sqrt(3.0);
  for (int it = 0; it < iterations; ++it) {
    // inverse transpose = cofactor matrix / det
    const auto e = [&](int r, int c) { return x.select(-2, r).select(-1, c); };
    const torch::Tensor c00 = e(1, 1) * e(2, 2) - e(1, 2) * e(2, 1), c01 = e(1, 2) * e(2, 0) - e(1, 0) * e(2, 2),
                        c02 = e(1, 0) * e(2, 1) - e(1, 1) * e(2, 0), c10 = e(0, 2) * e(2, 1) - e(0, 1) * e(2, 2),
                        c11 = e(0, 0) * e(2, 2) - e(0, 2) * e(2, 0), c12 = e(0, 1) * e(2, 0) - e(0, 0) * e(2, 1),
                        c20 = e(0, 1) * e(1, 2) - e(0, 2) * e(1, 1), c21 = e(0, 2) * e(1, 0) - e(0, 0) * e(1, 2),
                        c22 = e(0, 0) * e(1, 1) - e(0, 1) * e(1, 0);
    const torch::Tensor det = e(0, 0) * c00 + e(0, 1) * c01 + e(0, 2) * c02;
    const torch::Tensor safe = torch::where(det.abs() < 1e-12, torch::full_like(det, 1e-12), det);
    const torch::Tensor cof = torch::stack({c00, c01, c02, c10, c11, c12, c20, c21, c22}, -1).view(x.sizes());
    x = 0.5 * (x + cof / safe.unsqueeze(-1).unsqueeze(-1));
  }
  return x;
}

ArapEnergy::ArapEnergy(const MatX3f& rest, const MatX3i& faces) : vertices_(rest.rows()) {
  std::set<std::pair<int, int>> edges;
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int a = faces(f, k), b = faces(f, (k + 1) % 3);
      edges.insert({a, b});
      edges.insert({b, a});
    }
  }
  std::vector<int64_t> from, to;
  std::vector<float> e;
  for (const auto& [a, b] : edges) {
    from.push_back(a);
    to.push_back(b);
    for (int c = 0; c < 3; ++c) e.push_back(rest(b, c) - rest(a, c));
  }
  from_ = torch::tensor(from, torch::kInt64);
  to_ = torch::tensor(to, torch::kInt64);
  rest_edges_ = torch::tensor(e).view({-1, 3});
}

torch::Tensor ArapEnergy::rotations(const torch::Tensor& deformed) const {
  torch::NoGradGuard no_grad;
  const int64_t B = deformed.size(0);
  const torch::Tensor d = deformed.index_select(1, to_) - deformed.index_select(1, from_);  // (B,E,3)
  // S_i = sum_j e_ij e'_ij^T; R_i = polar(S_i^T) maps rest edges onto deformed ones.
  const torch::Tensor outer = rest_edges_.unsqueeze(0).unsqueeze(-1) * d.unsqueeze(-2);  // (B,E,3,3)
  torch::Tensor s = torch::zeros({B, vertices_, 3, 3}, deformed.options());
  s.index_add_(1, from_, outer);
  torch::Tensor r = polar_rotation(s.transpose(-2, -1).reshape({-1, 3, 3}));
  // A one-ring that collapsed (or a Newton step through a singular matrix) keeps the identity.
  const torch::Tensor ok = torch::isfinite(r).all(-1).all(-1) &
                           ((torch::matmul(r, r.transpose(-2, -1)) - torch::eye(3, r.options())).abs().amax({-2, -1}) < 1e-3);
  r = torch::where(ok.view({-1, 1, 1}), r, torch::eye(3, r.options()).expand_as(r));
  return r.view({B, vertices_, 3, 3});
}

torch::Tensor ArapEnergy::operator()(const torch::Tensor& deformed) const {
  const torch::Tensor r = rotations(deformed).index_select(1, from_);                     // (B,E,3,3)
  const torch::Tensor d = deformed.index_select(1, to_) - deformed.index_select(1, from_);  // (B,E,3)
  const torch::Tensor rotated = torch::matmul(r, rest_edges_.view({1, -1, 3, 1})).squeeze(-1);
  return (d - rotated).pow(2).sum(-1).mean();
}

}  // namespace atu::fit
