#include "atu/eval/tracking_metrics.h"

#include <Eigen/Geometry>

namespace atu::eval {

torch::Tensor procrustes_align(const torch::Tensor& x, const torch::Tensor& y) {
  const torch::Tensor xc = x.to(torch::kFloat64).contiguous(), yc = y.to(torch::kFloat64).contiguous();
  torch::Tensor out = torch::empty_like(xc);
  const int64_t T = xc.size(0), K = xc.size(1);
  for (int64_t t = 0; t < T; ++t) {
    const Eigen::Map<const Eigen::Matrix<double, 3, Eigen::Dynamic>> a(xc[t].data_ptr<double>(), 3, K);
    const Eigen::Map<const Eigen::Matrix<double, 3, Eigen::Dynamic>> b(yc[t].data_ptr<double>(), 3, K);
    const Eigen::Matrix4d s = Eigen::umeyama(a, b, true);
    Eigen::Map<Eigen::Matrix<double, 3, Eigen::Dynamic>> o(out[t].data_ptr<double>(), 3, K);
    o = (s.block<3, 3>(0, 0) * a).colwise() + s.block<3, 1>(0, 3);
  }
  return out.to(x.scalar_type());
}

MotionErrors motion_errors(const torch::Tensor& joints, const torch::Tensor& gt_joints, const torch::Tensor& vertices,
                           const torch::Tensor& gt_vertices, double fps, int64_t pelvis,
                           const torch::Tensor& cam_from_world) {
  MotionErrors e;
  const torch::Tensor j = joints.to(torch::kFloat64), g = gt_joints.to(torch::kFloat64);
  const torch::Tensor root = j.select(1, pelvis).unsqueeze(1), gt_root = g.select(1, pelvis).unsqueeze(1);
  const torch::Tensor joint_error = (j - root) - (g - gt_root);  // (T,K,3)
  e.mpjpe = joint_error.norm(2, -1).mean().item<double>();
  e.first_frame_mpjpe = joint_error[0].norm(2, -1).mean().item<double>();
  if (cam_from_world.defined()) {
    const torch::Tensor in_camera = torch::matmul(joint_error, cam_from_world.to(torch::kFloat64).t());
    e.depth_error = in_camera.select(-1, 2).abs().mean().item<double>();
    e.image_plane_error = in_camera.slice(-1, 0, 2).norm(2, -1).mean().item<double>();
  }
  e.pa_mpjpe = (procrustes_align(j, g) - g).norm(2, -1).mean().item<double>();
  if (vertices.defined() && gt_vertices.defined()) {
    const torch::Tensor v = vertices.to(torch::kFloat64) - root, gv = gt_vertices.to(torch::kFloat64) - gt_root;
    e.pve = (v - gv).norm(2, -1).mean().item<double>();
  }
  if (j.size(0) >= 3) {
    const auto accel = [](const torch::Tensor& x) { return x.slice(0, 2) - 2 * x.slice(0, 1, -1) + x.slice(0, 0, -2); };
    const torch::Tensor a = accel(j - root), a_gt = accel(g - gt_root);
    const double per_frame2 = (a - a_gt).norm(2, -1).mean().item<double>();
    e.accel = per_frame2 * fps * fps;
    e.truth_accel = a_gt.norm(2, -1).mean().item<double>() * fps * fps;
    e.tracked_accel = a.norm(2, -1).mean().item<double>() * fps * fps;
    e.accel_mm_per_frame2 = 1000 * per_frame2;
  }
  return e;
}

}  // namespace atu::eval
