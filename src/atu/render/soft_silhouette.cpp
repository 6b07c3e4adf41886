#include "atu/render/soft_silhouette.h"

#include "atu/core/error.h"
#include "atu/render/project.h"

namespace atu::render {
namespace {

using torch::autograd::AutogradContext;
using torch::autograd::tensor_list;

class SoftSilhouetteFunction : public torch::autograd::Function<SoftSilhouetteFunction> {
 public:
  // needed (B,H,W) bool, or (0,) bool for every pixel: apply() takes no undefined tensor.
  static torch::Tensor forward(AutogradContext* ctx, const torch::Tensor& pixels, const torch::Tensor& valid,
                               const torch::Tensor& faces, int64_t height, int64_t width, double sigma, double epsilon,
                               const torch::Tensor& needed) {
    if (pixels.is_cuda()) {
      fail(ErrorCode::kUnsupported, "soft silhouette", "", "this build has no CUDA kernel for the soft silhouette");
    }
    const auto out = kernels::soft_silhouette_forward_cpu(pixels, valid, faces, static_cast<int>(height),
                                                          static_cast<int>(width), sigma, epsilon,
                                                          needed.numel() > 0 ? needed : torch::Tensor());
    ctx->save_for_backward({pixels, valid, faces, out[1]});
    ctx->saved_data["sigma"] = sigma;
    ctx->saved_data["epsilon"] = epsilon;
    return out[0];
  }

  static tensor_list backward(AutogradContext* ctx, tensor_list grad_outputs) {
    const auto saved = ctx->get_saved_variables();
    const torch::Tensor grad = kernels::soft_silhouette_backward_cpu(
        grad_outputs[0].contiguous(), saved[3], saved[0], saved[1], saved[2], ctx->saved_data["sigma"].toDouble(),
        ctx->saved_data["epsilon"].toDouble());
    return {grad,           torch::Tensor(), torch::Tensor(), torch::Tensor(),
            torch::Tensor(), torch::Tensor(), torch::Tensor(), torch::Tensor()};
  }
};

}  // namespace

torch::Tensor soft_silhouette_2d(const torch::Tensor& pixels, const torch::Tensor& valid, const torch::Tensor& faces,
                                 int height, int width, double sigma, double epsilon, const torch::Tensor& needed) {
  if (pixels.dim() != 3 || pixels.size(2) != 2) fail(ErrorCode::kBadValue, "soft silhouette", "", "pixels must be (B,V,2)");
  if (needed.defined() && (needed.scalar_type() != torch::kBool || needed.dim() != 3 || needed.size(0) != pixels.size(0) ||
                           needed.size(1) != height || needed.size(2) != width)) {
    fail(ErrorCode::kBadValue, "soft silhouette", "", "needed must be ({},{},{}) bool", pixels.size(0), height, width);
  }
  if (faces.dim() != 2 || faces.size(1) != 3 || faces.scalar_type() != torch::kInt64) {
    fail(ErrorCode::kBadValue, "soft silhouette", "", "faces must be (F,3) int64");
  }
  if (height <= 0 || width <= 0) fail(ErrorCode::kBadValue, "soft silhouette", "", "image size {}x{} is empty", width, height);
  if (!(sigma > 0) || !(epsilon > 0 && epsilon < 0.5)) {
    fail(ErrorCode::kBadValue, "soft silhouette", "", "sigma must be positive and epsilon in (0, 0.5)");
  }
  return SoftSilhouetteFunction::apply(pixels.contiguous(), valid.contiguous(), faces.contiguous(), height, width, sigma,
                                       epsilon, needed.defined() ? needed.contiguous() : torch::empty({0}, torch::kBool));
}

torch::Tensor soft_silhouette(const torch::Tensor& vertices, const torch::Tensor& faces, const std::vector<Camera>& cameras,
                              int height, int width, const SoftSilhouetteOptions& options, const torch::Tensor& needed) {
  for (const Camera& c : cameras) {
    if (c.width != width || c.height != height) {
      fail(ErrorCode::kBadValue, "soft silhouette", "", "camera is {}x{}, the image {}x{} (resize the camera)", c.width,
           c.height, width, height);
    }
  }
  const Projected p = project_vertices(vertices, cameras);
  return soft_silhouette_2d(p.pixels, p.depth.detach() > options.near, faces, height, width, options.sigma, options.epsilon,
                            needed);
}

}  // namespace atu::render
