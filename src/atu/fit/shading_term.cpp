#include "atu/fit/shading_term.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "atu/body/joint_names.h"
#include "atu/body/point_maps.h"
#include "atu/core/error.h"
#include "atu/render/interpolate.h"
#include "atu/render/project.h"

namespace atu::fit {
torch::Tensor vertex_normals(const torch::Tensor& vertices, const torch::Tensor& faces) {
  const torch::Tensor i0 = faces.select(1, 0), i1 = faces.select(1, 1), i2 = faces.select(1, 2);
  const torch::Tensor v0 = vertices.index_select(1, i0), v1 = vertices.index_select(1, i1), v2 = vertices.index_select(1, i2);
  const torch::Tensor face_normals = torch::cross(v1 - v0, v2 - v0, -1);  // (B,F,3), length = twice the area
  torch::Tensor n = torch::zeros_like(vertices);
  n = n.index_add(1, i0, face_normals).index_add(1, i1, face_normals).index_add(1, i2, face_normals);
  return n / n.norm(2, -1, true).clamp_min(1e-12);
}

LambertRender render_lambert(const torch::Tensor& vertices, const torch::Tensor& faces, const render::Camera& camera,
                             int height, int width, const ShadingTermOptions& options,
                             const torch::Tensor& vertex_weight) {
  const render::ShadeOptions& shade = options.shade;
  const torch::Tensor R = render::cam_from_world_rotations({camera}, 1, vertices.options())[0];  // (3,3)
  const torch::Tensor t = torch::tensor({camera.cam_from_world_translation.x(), camera.cam_from_world_translation.y(),
                                         camera.cam_from_world_translation.z()}).to(vertices.scalar_type());
  const torch::Tensor normals_in_cam = torch::matmul(vertex_normals(vertices, faces), R.t());  // (B,V,3)
  const torch::Tensor in_cam = torch::matmul(vertices.detach(), R.t()) + t;  // (B,V,3), no gradient
  // The weight and the depth ride along as further channels, without gradient.
  const bool weighted = vertex_weight.defined();
  const bool occluding = options.occlusion_margin > 0;
  std::vector<torch::Tensor> channels{normals_in_cam};
  if (weighted) {
    channels.push_back(vertex_weight.to(vertices.scalar_type()).view({1, -1, 1}).expand({normals_in_cam.size(0), -1, 1}));
  }
  if (occluding) channels.push_back(in_cam.slice(-1, 2, 3));  // camera-space depth
  const torch::Tensor attributes = channels.size() == 1 ? normals_in_cam : torch::cat(channels, -1);
  const render::Interpolated r = render::interpolate(vertices, faces, {camera}, height, width, attributes);
  // Which side of each face the camera sees, as render_shaded decides it: the face normal
  // against the viewing ray to a corner.
  torch::Tensor side;
  {
    torch::NoGradGuard no_grad;
    const torch::Tensor p0 = in_cam.index_select(1, faces.select(1, 0));
    const torch::Tensor fn = torch::cross(in_cam.index_select(1, faces.select(1, 1)) - p0,
                                          in_cam.index_select(1, faces.select(1, 2)) - p0, -1);
    const torch::Tensor face_side = torch::where((fn * p0).sum(-1) > 0, -1.0, 1.0).to(vertices.scalar_type());  // (B,F)
    const int64_t B = vertices.size(0);
    side = face_side.gather(1, r.face_id.clamp_min(0).view({B, -1})).view({B, height, width});
  }
  const Eigen::Vector3f l = shade.light_in_cam.normalized();
  const torch::Tensor light = torch::tensor({l.x(), l.y(), l.z()}).to(vertices.scalar_type());
  const torch::Tensor n = channels.size() == 1 ? r.image : r.image.slice(-1, 0, 3);  // (B,h,w,3)
  const torch::Tensor lambert = torch::relu(side * (n * light).sum(-1) / n.norm(2, -1).clamp_min(1e-8));
  const torch::Tensor covered = r.mask.to(vertices.scalar_type());
  LambertRender out{shade.albedo * (shade.ambient + (1 - shade.ambient) * lambert) * covered, r.mask, {}};
  if (weighted) out.weight = r.image.select(-1, 3).detach();
  if (occluding) {
    // Whole pixels; the 1e-6 keeps a margin meant as k pixels at this size (k / height) from
    // rounding down to k - 1.
    const double margin_px = std::floor(options.occlusion_margin * height + 1e-6);
    const torch::Tensor edges = occlusion_edge_weight(r.image.select(-1, weighted ? 4 : 3).detach(), r.mask,
                                                      margin_px, options.occlusion_step);
    out.weight = weighted ? out.weight * edges : edges;
  }
  return out;
}

torch::Tensor occlusion_edge_weight(const torch::Tensor& depth, const torch::Tensor& covered, double margin, double step) {
  if (!(margin >= 0) || !(step > 0)) {
    fail(ErrorCode::kBadValue, "tracking", "", "the shading term's occlusion margin must be >= 0 and its depth step > 0, not {} and {}",
         margin, step);
  }
  torch::NoGradGuard no_grad;
  const torch::Tensor d = depth.to(torch::kFloat32);
  const torch::Tensor c = covered.to(torch::kBool);
  // A 4-neighbour pair, both covered, whose depths differ by more than step marks both pixels.
  const auto step_between = [&](int64_t dim) {
    const int64_t n = d.size(dim);
    const torch::Tensor a = d.narrow(dim, 0, n - 1), b = d.narrow(dim, 1, n - 1);
    return c.narrow(dim, 0, n - 1) & c.narrow(dim, 1, n - 1) & ((a - b).abs() > step);
  };
  torch::Tensor edge = torch::zeros_like(c);
  for (const int64_t dim : {1, 2}) {
    const torch::Tensor pair = step_between(dim);
    const int64_t n = d.size(dim);
    edge.narrow(dim, 0, n - 1).logical_or_(pair);
    edge.narrow(dim, 1, n - 1).logical_or_(pair);
  }
  const int64_t r = static_cast<int64_t>(margin);
  torch::Tensor near_edge = edge.to(torch::kFloat32);
  if (r > 0) near_edge = torch::max_pool2d(near_edge.unsqueeze(1), {2 * r + 1, 2 * r + 1}, {1, 1}, {r, r}).squeeze(1);
  return (1 - near_edge).to(depth.scalar_type());
}

torch::Tensor shading_loss(const torch::Tensor& vertices, const torch::Tensor& faces, const render::Camera& camera,
                           const torch::Tensor& observed_intensity, const torch::Tensor& observed_silhouette,
                           const ShadingTermOptions& o) {
  const int height = static_cast<int>(observed_intensity.size(1)), width = static_cast<int>(observed_intensity.size(2));
  return shading_loss(render_lambert(vertices, faces, camera, height, width, o), observed_intensity, observed_silhouette, o);
}

torch::Tensor shading_loss(const LambertRender& r, const torch::Tensor& observed_intensity,
                           const torch::Tensor& observed_silhouette, const ShadingTermOptions& o) {
  const torch::Tensor valid = (r.mask & (observed_silhouette > o.interior)).to(r.intensity.scalar_type());  // (B,h,w)
  const torch::Tensor count = valid.sum({1, 2});                                                            // (B)
  torch::Tensor predicted = r.intensity;
  if (o.fit_gain) {
    torch::Tensor gain, offset;  // (B,1,1): least squares of the video's grey on the render's, per frame
    {
      torch::NoGradGuard no_grad;
      const torch::Tensor n = count.clamp_min(1).view({-1, 1, 1});
      const torch::Tensor x = r.intensity.detach(), y = observed_intensity;
      const torch::Tensor mx = (x * valid).sum({1, 2}, true) / n, my = (y * valid).sum({1, 2}, true) / n;
      const torch::Tensor var = ((x - mx).pow(2) * valid).sum({1, 2}, true) / n;
      const torch::Tensor cov = ((x - mx) * (y - my) * valid).sum({1, 2}, true) / n;
      // A flat render (too few pixels, one face) has no gain to fit: keep the render's own.
      gain = torch::where(var > 1e-6, cov / var.clamp_min(1e-6), torch::ones_like(var)).clamp(0.25, 4.0);
      offset = my - gain * mx;
    }
    predicted = gain * predicted + offset;
  }
  const double c = o.charbonnier;
  const torch::Tensor residual = ((predicted - observed_intensity).pow(2) + c * c).sqrt() - c;
  const torch::Tensor used = (count >= 16).to(residual.scalar_type());  // (B)
  const torch::Tensor counted = r.weight.defined() ? valid * r.weight : valid;
  const torch::Tensor per_frame = (residual * counted).sum({1, 2}) / count.clamp_min(1);
  return (per_frame * used).sum() / used.sum().clamp_min(1);
}

torch::Tensor leg_shading_weights(const body::BodyModelData& data, const Binding& binding, double leg_weight) {
  if (!(leg_weight >= 0)) fail(ErrorCode::kBadValue, "tracking", "", "the legs' shading weight must be >= 0, not {}", leg_weight);
  std::vector<char> leg(data.num_joints(), 0);
  for (const char* hip : {"left_hip", "right_hip"}) {
    const int j = body::model_joint_of_smpl(data, body::smpl_joint_index(hip));
    if (j >= 0) leg[j] = 1;
  }
  for (int j = 0; j < data.num_joints(); ++j) {
    if (data.parents[j] >= 0 && leg[data.parents[j]]) leg[j] = 1;  // parents[j] < j
  }
  std::vector<float> body_leg(data.num_vertices(), 0.0f);
  for (int v = 0; v < data.num_vertices(); ++v) {
    for (int j = 0; j < data.num_joints(); ++j) {
      if (leg[j]) body_leg[v] += data.skinning_weights(v, j);
    }
  }
  const int64_t V = static_cast<int64_t>(binding.face.size());
  torch::Tensor weight = torch::empty({V}, torch::kFloat32);
  auto w = weight.accessor<float, 1>();
  for (int64_t v = 0; v < V; ++v) {
    double share = 0;
    for (int k = 0; k < 3; ++k) share += binding.barycentric(v, k) * body_leg[data.faces(binding.face[v], k)];
    w[v] = static_cast<float>(1.0 + (leg_weight - 1.0) * std::clamp(share, 0.0, 1.0));
  }
  return weight;
}

}  // namespace atu::fit
