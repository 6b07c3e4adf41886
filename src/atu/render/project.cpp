#include "atu/render/project.h"

#include "atu/core/error.h"

namespace atu::render {
namespace {

const Camera& camera_for(const std::vector<Camera>& cameras, int64_t b) {
  return cameras.size() == 1 ? cameras[0] : cameras[static_cast<size_t>(b)];
}

}  // namespace

torch::Tensor cam_from_world_rotations(const std::vector<Camera>& cameras, int64_t batch, const torch::TensorOptions& options) {
  torch::Tensor r = torch::empty({batch, 3, 3}, torch::kFloat32);
  auto a = r.accessor<float, 3>();
  for (int64_t b = 0; b < batch; ++b) {
    const Camera& c = camera_for(cameras, b);
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) a[b][i][j] = c.cam_from_world_rotation(i, j);
  }
  return r.to(options);
}

Projected project_vertices(const torch::Tensor& vertices, const std::vector<Camera>& cameras) {
  const int64_t batch = vertices.size(0);
  if (vertices.dim() != 3 || vertices.size(2) != 3) fail(ErrorCode::kBadValue, "projection", "", "vertices must be (B,V,3)");
  if (cameras.size() != 1 && static_cast<int64_t>(cameras.size()) != batch) {
    fail(ErrorCode::kBadValue, "projection", "", "{} cameras for a batch of {}", cameras.size(), batch);
  }
  const torch::TensorOptions o = vertices.options();
  torch::Tensor t = torch::empty({batch, 1, 3}, torch::kFloat32);
  torch::Tensor k = torch::empty({batch, 1, 4}, torch::kFloat32);  // fx, fy, cx, cy
  for (int64_t b = 0; b < batch; ++b) {
    const Camera& c = camera_for(cameras, b);
    for (int i = 0; i < 3; ++i) t[b][0][i] = c.cam_from_world_translation[i];
    k[b][0][0] = c.fx;
    k[b][0][1] = c.fy;
    k[b][0][2] = c.cx;
    k[b][0][3] = c.cy;
  }
  t = t.to(o);
  k = k.to(o);
  const torch::Tensor in_cam = torch::matmul(vertices, cam_from_world_rotations(cameras, batch, o).transpose(1, 2)) + t;
  const torch::Tensor z = in_cam.select(2, 2);
  // Points behind the camera get a positive stand-in depth so the division stays finite;
  // the renderers ignore faces with any vertex behind their near plane.
  const torch::Tensor safe_z = torch::where(z.abs() < 1e-9, torch::full_like(z, 1e-9), z);
  const torch::Tensor x = k.select(2, 0) * in_cam.select(2, 0) / safe_z + k.select(2, 2);
  const torch::Tensor y = k.select(2, 1) * in_cam.select(2, 1) / safe_z + k.select(2, 3);
  return {torch::stack({x, y}, 2), z};
}

}  // namespace atu::render
