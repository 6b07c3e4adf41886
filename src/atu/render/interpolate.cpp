#include "atu/render/interpolate.h"

#include "atu/core/error.h"
#include "atu/render/project.h"
#include "atu/render/rasterize.h"

namespace atu::render {
namespace {

using torch::autograd::AutogradContext;
using torch::autograd::tensor_list;

class InterpolateFunction : public torch::autograd::Function<InterpolateFunction> {
 public:
  static torch::Tensor forward(AutogradContext* ctx, const torch::Tensor& pixels, const torch::Tensor& depth,
                               const torch::Tensor& attributes, const torch::Tensor& faces, const torch::Tensor& face_id,
                               const torch::Tensor& raster_bary, double near) {
    if (pixels.is_cuda()) fail(ErrorCode::kUnsupported, "interpolate", "", "this build has no CUDA kernel for interpolate");
    ctx->save_for_backward({pixels, depth, attributes, faces, face_id, raster_bary});
    ctx->saved_data["near"] = near;
    return kernels::interpolate_forward_cpu(pixels, depth, faces, face_id, raster_bary, attributes, near);
  }

  static tensor_list backward(AutogradContext* ctx, tensor_list grad_outputs) {
    const auto s = ctx->get_saved_variables();
    const auto g = kernels::interpolate_backward_cpu(grad_outputs[0].contiguous(), s[0], s[1], s[3], s[4], s[5], s[2],
                                                     ctx->saved_data["near"].toDouble());
    return {g[0], g[1], g[2], torch::Tensor(), torch::Tensor(), torch::Tensor(), torch::Tensor()};
  }
};

}  // namespace

Interpolated interpolate(const torch::Tensor& vertices, const torch::Tensor& faces, const std::vector<Camera>& cameras,
                         int height, int width, const torch::Tensor& attributes, double near) {
  const int64_t batch = vertices.size(0), nv = vertices.size(1);
  if (attributes.dim() != 3 || (attributes.size(0) != 1 && attributes.size(0) != batch) || attributes.size(1) != nv) {
    fail(ErrorCode::kBadValue, "interpolate", "", "attributes must be (B,V,C) or (1,V,C) for {} vertices", nv);
  }
  if (faces.dim() != 2 || faces.size(1) != 3 || faces.scalar_type() != torch::kInt64) {
    fail(ErrorCode::kBadValue, "interpolate", "", "faces must be (F,3) int64");
  }
  for (const Camera& c : cameras) {
    if (c.width != width || c.height != height) {
      fail(ErrorCode::kBadValue, "interpolate", "", "camera is {}x{}, the image {}x{}", c.width, c.height, width, height);
    }
  }
  // Face selection (not differentiable): the z-buffer rasterizer on each image.
  torch::Tensor face_id = torch::empty({batch, height, width}, torch::kInt64);
  torch::Tensor raster_bary = torch::empty({batch, height, width, 3}, vertices.scalar_type());
  const torch::Tensor v32 = vertices.detach().to(torch::kFloat32).contiguous();
  const torch::Tensor f32 = faces.to(torch::kInt32).contiguous();
  const MatX3i face_matrix = Eigen::Map<const MatX3i>(f32.data_ptr<int>(), faces.size(0), 3);
  RasterOptions options;
  options.near = static_cast<float>(near);
  for (int64_t b = 0; b < batch; ++b) {
    const MatX3f v = Eigen::Map<const MatX3f>(v32[b].data_ptr<float>(), nv, 3);
    const RasterBuffers r = rasterize(v, face_matrix, cameras.size() == 1 ? cameras[0] : cameras[b], options);
    std::copy(r.face_id.begin(), r.face_id.end(), face_id[b].data_ptr<int64_t>());
    torch::Tensor bary = torch::from_blob(const_cast<float*>(r.bary.data()), {height, width, 3}, torch::kFloat32);
    raster_bary[b].copy_(bary);
  }
  const Projected p = project_vertices(vertices, cameras);
  Interpolated out;
  out.image = InterpolateFunction::apply(p.pixels.contiguous(), p.depth.contiguous(), attributes.contiguous(), faces.contiguous(),
                                         face_id, raster_bary, near);
  out.mask = face_id >= 0;
  out.face_id = face_id;
  return out;
}

}  // namespace atu::render
