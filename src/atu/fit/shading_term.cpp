#include "atu/fit/shading_term.h"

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
                             int height, int width, const render::ShadeOptions& shade) {
  const torch::Tensor R = render::cam_from_world_rotations({camera}, 1, vertices.options())[0];  // (3,3)
  const torch::Tensor t = torch::tensor({camera.cam_from_world_translation.x(), camera.cam_from_world_translation.y(),
                                         camera.cam_from_world_translation.z()}).to(vertices.scalar_type());
  const torch::Tensor normals_in_cam = torch::matmul(vertex_normals(vertices, faces), R.t());  // (B,V,3)
  const render::Interpolated r = render::interpolate(vertices, faces, {camera}, height, width, normals_in_cam);
  // Which side of each face the camera sees, as render_shaded decides it: the face normal
  // against the viewing ray to a corner.
  torch::Tensor side;
  {
    torch::NoGradGuard no_grad;
    const torch::Tensor in_cam = torch::matmul(vertices.detach(), R.t()) + t;  // (B,V,3)
    const torch::Tensor p0 = in_cam.index_select(1, faces.select(1, 0));
    const torch::Tensor fn = torch::cross(in_cam.index_select(1, faces.select(1, 1)) - p0,
                                          in_cam.index_select(1, faces.select(1, 2)) - p0, -1);
    const torch::Tensor face_side = torch::where((fn * p0).sum(-1) > 0, -1.0, 1.0).to(vertices.scalar_type());  // (B,F)
    const int64_t B = vertices.size(0);
    side = face_side.gather(1, r.face_id.clamp_min(0).view({B, -1})).view({B, height, width});
  }
  const Eigen::Vector3f l = shade.light_in_cam.normalized();
  const torch::Tensor light = torch::tensor({l.x(), l.y(), l.z()}).to(vertices.scalar_type());
  const torch::Tensor n = r.image;  // (B,h,w,3)
  const torch::Tensor lambert = torch::relu(side * (n * light).sum(-1) / n.norm(2, -1).clamp_min(1e-8));
  const torch::Tensor covered = r.mask.to(vertices.scalar_type());
  return {shade.albedo * (shade.ambient + (1 - shade.ambient) * lambert) * covered, r.mask};
}

torch::Tensor shading_loss(const torch::Tensor& vertices, const torch::Tensor& faces, const render::Camera& camera,
                           const torch::Tensor& observed_intensity, const torch::Tensor& observed_silhouette,
                           const ShadingTermOptions& o) {
  const int height = static_cast<int>(observed_intensity.size(1)), width = static_cast<int>(observed_intensity.size(2));
  return shading_loss(render_lambert(vertices, faces, camera, height, width, o.shade), observed_intensity, observed_silhouette, o);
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
  const torch::Tensor per_frame = (residual * valid).sum({1, 2}) / count.clamp_min(1);
  return (per_frame * used).sum() / used.sum().clamp_min(1);
}

}  // namespace atu::fit
