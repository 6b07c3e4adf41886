#include "atu/geometry/normalize.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "atu/core/error.h"

namespace atu::geometry {
namespace {

int axis_index(UpAxis axis) {
  switch (axis) {
    case UpAxis::kPosX: case UpAxis::kNegX: return 0;
    case UpAxis::kPosY: case UpAxis::kNegY: return 1;
    default: return 2;
  }
}

UpAxis make_axis(int index, bool positive) {
  static const UpAxis pos[3] = {UpAxis::kPosX, UpAxis::kPosY, UpAxis::kPosZ};
  static const UpAxis neg[3] = {UpAxis::kNegX, UpAxis::kNegY, UpAxis::kNegZ};
  return positive ? pos[index] : neg[index];
}

// Points spread over the surface with the area they stand for. Large faces (low-poly and
// box-like meshes) get several points so that the occupancy grid below sees them as solid.
struct AreaSamples {
  MatX3f points;
  Eigen::VectorXf areas;
  double total = 0.0;
};

AreaSamples area_samples(const TriangleMesh& mesh, float spacing) {
  const Eigen::VectorXf face_area = face_areas(mesh.vertices, mesh.faces);
  std::vector<int> per_edge(static_cast<size_t>(mesh.faces.rows()));
  size_t count = 0;
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
    const Eigen::Vector3f a = mesh.vertices.row(mesh.faces(f, 0)), b = mesh.vertices.row(mesh.faces(f, 1)),
                          c = mesh.vertices.row(mesh.faces(f, 2));
    const float longest = std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
    const int n = std::clamp(static_cast<int>(std::ceil(longest / spacing)), 1, 64);
    per_edge[f] = n;
    count += n == 1 ? 1 : static_cast<size_t>((n + 1) * (n + 2) / 2);
  }
  AreaSamples s;
  s.points.resize(static_cast<Eigen::Index>(count), 3);
  s.areas.resize(static_cast<Eigen::Index>(count));
  Eigen::Index out = 0;
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
    const Eigen::Vector3f a = mesh.vertices.row(mesh.faces(f, 0)), b = mesh.vertices.row(mesh.faces(f, 1)),
                          c = mesh.vertices.row(mesh.faces(f, 2));
    const int n = per_edge[f];
    if (n == 1) {
      s.points.row(out) = ((a + b + c) / 3.0f).transpose();
      s.areas(out++) = face_area(f);
      continue;
    }
    const float weight = face_area(f) / static_cast<float>((n + 1) * (n + 2) / 2);
    for (int i = 0; i <= n; ++i) {
      for (int j = 0; i + j <= n; ++j) {
        const float u = static_cast<float>(i) / n, v = static_cast<float>(j) / n;
        s.points.row(out) = (a + u * (b - a) + v * (c - a)).transpose();
        s.areas(out++) = weight;
      }
    }
  }
  s.total = s.areas.cast<double>().sum();
  return s;
}

// Fraction of surface area whose centroid lies in the middle 40% of the axis.
double central_concentration(const AreaSamples& s, int axis, float lo, float hi) {
  const float a = lo + 0.3f * (hi - lo), b = lo + 0.7f * (hi - lo);
  double inside = 0.0;
  for (Eigen::Index f = 0; f < s.points.rows(); ++f) {
    const float c = s.points(f, axis);
    if (c >= a && c <= b) inside += s.areas(f);
  }
  return s.total > 0 ? inside / s.total : 0.0;
}

// Number of separate blobs (8-connected cells of a 24x24 occupancy grid over the other two
// axes, spanning the slab itself) formed by the surface within `depth` of one end of the
// axis. Blobs with under 3% of the slab's area are ignored (stray vertices, a fingertip).
// min_cell keeps cells above the sample spacing so a solid surface stays connected.
int blobs_at_end(const AreaSamples& s, int axis, float end, float depth, float min_cell) {
  constexpr int kGrid = 24;
  const int u = (axis + 1) % 3, v = (axis + 2) % 3;
  Eigen::AlignedBox2f slab_box;
  for (Eigen::Index f = 0; f < s.points.rows(); ++f) {
    if (std::abs(s.points(f, axis) - end) <= depth) slab_box.extend(Eigen::Vector2f(s.points(f, u), s.points(f, v)));
  }
  if (slab_box.isEmpty()) return 0;
  const float u0 = slab_box.min().x(), v0 = slab_box.min().y();
  const float cell_size = std::max(min_cell, slab_box.sizes().maxCoeff() / kGrid);
  std::vector<double> cell(kGrid * kGrid, 0.0);
  double slab = 0.0;
  for (Eigen::Index f = 0; f < s.points.rows(); ++f) {
    if (std::abs(s.points(f, axis) - end) > depth) continue;
    const int i = std::clamp(static_cast<int>((s.points(f, u) - u0) / cell_size), 0, kGrid - 1);
    const int j = std::clamp(static_cast<int>((s.points(f, v) - v0) / cell_size), 0, kGrid - 1);
    cell[i * kGrid + j] += s.areas(f);
    slab += s.areas(f);
  }
  std::vector<int> label(kGrid * kGrid, -1);
  int blobs = 0;
  for (int start = 0; start < kGrid * kGrid; ++start) {
    if (cell[start] <= 0 || label[start] >= 0) continue;
    double blob_area = 0.0;
    std::vector<int> stack{start};
    label[start] = start;
    while (!stack.empty()) {
      const int c = stack.back();
      stack.pop_back();
      blob_area += cell[c];
      const int ci = c / kGrid, cj = c % kGrid;
      for (int di = -1; di <= 1; ++di) {
        for (int dj = -1; dj <= 1; ++dj) {
          const int ni = ci + di, nj = cj + dj;
          if (ni < 0 || nj < 0 || ni >= kGrid || nj >= kGrid) continue;
          const int n = ni * kGrid + nj;
          if (cell[n] > 0 && label[n] < 0) {
            label[n] = start;
            stack.push_back(n);
          }
        }
      }
    }
    if (blob_area >= 0.03 * slab) ++blobs;
  }
  return blobs;
}

}  // namespace

UpAxis parse_up_axis(const std::string& text) {
  static const std::pair<const char*, UpAxis> names[] = {
      {"auto", UpAxis::kAuto}, {"x", UpAxis::kPosX},  {"+x", UpAxis::kPosX}, {"-x", UpAxis::kNegX},
      {"y", UpAxis::kPosY},    {"+y", UpAxis::kPosY}, {"-y", UpAxis::kNegY}, {"z", UpAxis::kPosZ},
      {"+z", UpAxis::kPosZ},   {"-z", UpAxis::kNegZ}};
  for (const auto& [name, axis] : names) {
    if (text == name) return axis;
  }
  fail(ErrorCode::kBadValue, "options", "", "--up must be auto, x, y, z, +x, -x, +y, -y, +z or -z (got '{}')", text);
}

std::string up_axis_name(UpAxis axis) {
  switch (axis) {
    case UpAxis::kAuto: return "auto";
    case UpAxis::kPosX: return "+x";
    case UpAxis::kNegX: return "-x";
    case UpAxis::kPosY: return "+y";
    case UpAxis::kNegY: return "-y";
    case UpAxis::kPosZ: return "+z";
    case UpAxis::kNegZ: return "-z";
  }
  return "?";
}

UpAxisDetection detect_up_axis(const TriangleMesh& mesh) {
  const Eigen::AlignedBox3f box = bounding_box(mesh.vertices);
  const Eigen::Vector3f size = box.sizes();
  std::array<int, 3> order{0, 1, 2};
  std::sort(order.begin(), order.end(), [&](int a, int b) { return size(a) > size(b); });
  // Samples close enough that a slab grid of ~1/24 of a foot-to-foot span stays connected.
  const float spacing = 0.003f * std::max(1e-12f, size(order[0]));
  const AreaSamples samples = area_samples(mesh, spacing);
  static const char* kAxisNames[3] = {"x", "y", "z"};

  UpAxisDetection result;
  int body_axis = order[0];
  if (size(order[0]) < 1.2f * size(order[1])) {
    const double c0 = central_concentration(samples, order[0], box.min()(order[0]), box.max()(order[0]));
    const double c1 = central_concentration(samples, order[1], box.min()(order[1]), box.max()(order[1]));
    body_axis = c0 <= c1 ? order[0] : order[1];
    result.reason = fmt::format(
        "extents of {} and {} are close ({:.3g} vs {:.3g}); {} spreads area along its length "
        "(middle 40% holds {:.0f}% vs {:.0f}%)",
        kAxisNames[order[0]], kAxisNames[order[1]], size(order[0]), size(order[1]),
        kAxisNames[body_axis], 100 * std::min(c0, c1), 100 * std::max(c0, c1));
  } else {
    result.reason = fmt::format("{} is the longest extent ({:.3g} vs {:.3g})", kAxisNames[body_axis],
                                size(order[0]), size(order[1]));
  }

  const float depth = 0.06f * size(body_axis);
  const int low = blobs_at_end(samples, body_axis, box.min()(body_axis), depth, 2 * spacing);
  const int high = blobs_at_end(samples, body_axis, box.max()(body_axis), depth, 2 * spacing);
  bool positive = true;
  if (low == 1 && high >= 2) {
    positive = false;
    result.reason += fmt::format("; two blobs (feet) at the + end, one at the - end: upside down");
  } else if (low >= 2 && high == 1) {
    result.reason += fmt::format("; feet at the - end");
  } else {
    result.reason += fmt::format("; ends look alike ({} vs {} blobs), keeping +", low, high);
  }
  result.axis = make_axis(body_axis, positive);
  return result;
}

Eigen::Matrix3f rotation_to_y_up(UpAxis axis) {
  Eigen::Matrix3f r;
  switch (axis) {
    case UpAxis::kAuto:
    case UpAxis::kPosY: r.setIdentity(); break;
    case UpAxis::kNegY: r << -1, 0, 0, 0, -1, 0, 0, 0, 1; break;
    // Z-up files (Blender) face -Y: (x, y, z) -> (x, z, -y) turns -Y into +Z.
    case UpAxis::kPosZ: r << 1, 0, 0, 0, 0, 1, 0, -1, 0; break;
    case UpAxis::kNegZ: r << 1, 0, 0, 0, 0, -1, 0, 1, 0; break;
    case UpAxis::kPosX: r << 0, -1, 0, 1, 0, 0, 0, 0, 1; break;
    case UpAxis::kNegX: r << 0, 1, 0, -1, 0, 0, 0, 0, 1; break;
  }
  return r;
}

Normalization compute_normalization(const TriangleMesh& mesh, UpAxis up) {
  Normalization n;
  if (mesh.vertices.rows() == 0) fail(ErrorCode::kBadValue, "normalisation", "", "mesh has no vertices");
  if (up == UpAxis::kAuto) {
    const UpAxisDetection detection = detect_up_axis(mesh);
    n.up = detection.axis;
    n.up_reason = "auto: " + detection.reason;
  } else {
    n.up = up;
    n.up_reason = "given";
  }
  n.rotation = rotation_to_y_up(n.up);
  const MatX3f rotated = transform_vertices(mesh.vertices, n.rotation, 1.0f, Eigen::Vector3f::Zero());
  const Eigen::AlignedBox3f box = bounding_box(rotated);
  const float height = box.sizes().y();
  if (!(height > 0) || !std::isfinite(height)) {
    fail(ErrorCode::kBadValue, "normalisation", "", "mesh has no extent along its up axis ({})", up_axis_name(n.up));
  }
  n.scale = 1.0f / height;
  n.offset = -n.scale * box.center();
  return n;
}

MatX3f Normalization::apply(const MatX3f& input_vertices) const {
  return transform_vertices(input_vertices, rotation, scale, offset);
}

MatX3f Normalization::invert(const MatX3f& normalized_vertices) const {
  const Eigen::Matrix3f inverse_rotation = rotation.transpose();
  return transform_vertices(normalized_vertices, inverse_rotation, 1.0f / scale, -(inverse_rotation * offset) / scale);
}

}  // namespace atu::geometry
