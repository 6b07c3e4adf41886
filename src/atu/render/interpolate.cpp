#include "atu/render/interpolate.h"

#include "atu/core/error.h"
#include "atu/core/parallel.h"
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
  // One image per thread: a single image's raster (about 2 ms for 30k faces at 192x320) gains
  // little from more threads, a batch of them gains their number.
  torch::Tensor face_id = torch::empty({batch, height, width}, torch::kInt64);
  torch::Tensor raster_bary = torch::empty({batch, height, width, 3}, torch::kFloat32);
  const torch::Tensor v32 = vertices.detach().to(torch::kFloat32).contiguous();
  const torch::Tensor f32 = faces.to(torch::kInt32).contiguous();
  const MatX3i face_matrix = Eigen::Map<const MatX3i>(f32.data_ptr<int>(), faces.size(0), 3);
  RasterOptions options;
  options.near = static_cast<float>(near);
  const float* v_all = v32.data_ptr<float>();
  int64_t* id_all = face_id.data_ptr<int64_t>();
  float* bary_all = raster_bary.data_ptr<float>();
  const int64_t pixels = static_cast<int64_t>(height) * width;
  parallel_for(0, batch, 1, [&](int64_t b0, int64_t b1) {
    for (int64_t b = b0; b < b1; ++b) {
      const MatX3f v = Eigen::Map<const MatX3f>(v_all + b * nv * 3, nv, 3);
      const RasterBuffers r = rasterize(v, face_matrix, cameras.size() == 1 ? cameras[0] : cameras[b], options);
      std::copy(r.face_id.begin(), r.face_id.end(), id_all + b * pixels);
      std::copy(r.bary.begin(), r.bary.end(), bary_all + b * pixels * 3);
    }
  });
  const Projected p = project_vertices(vertices, cameras);
  Interpolated out;
  out.image = InterpolateFunction::apply(p.pixels.contiguous(), p.depth.contiguous(), attributes.contiguous(), faces.contiguous(),
                                         face_id, raster_bary, near);
  out.mask = face_id >= 0;
  out.face_id = face_id;
  return out;
}

}  // namespace atu::render
