#include "atu/fit/shading_term.h"

#include <ATen/Parallel.h>

#include <algorithm>
#include <cstdint>
#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include "atu/body/joint_names.h"
#include "atu/body/point_maps.h"
#include "atu/core/error.h"
#include "atu/render/interpolate.h"
#include "atu/render/project.h"
#include "atu/render/vertex_normals.h"

namespace atu::fit {
namespace {

// Which side of its face each covered pixel sees, as render_shaded decides it: -1 where the
// face normal points away from the camera (the dot product of the normal with the ray to its
// first corner is positive), 1 elsewhere and on empty pixels. in_cam (B,V,3) camera-space
// vertices, faces (F,3) int64, face_id (B,h,w) int64 (-1: empty). No gradient. A loop rather
// than libtorch's gathers and cross product: it runs at every step of the tracker.
torch::Tensor pixel_sides(const torch::Tensor& in_cam, const torch::Tensor& faces, const torch::Tensor& face_id) {
  const torch::Tensor v = in_cam.to(torch::kFloat32).contiguous();
  const int64_t B = v.size(0), V = v.size(1), F = faces.size(0), pixels = face_id.size(1) * face_id.size(2);
  std::vector<float> face_side(static_cast<size_t>(B * F));
  const float* vert = v.data_ptr<float>();
  const int64_t* face = faces.data_ptr<int64_t>();
  at::parallel_for(0, B * F, 4096, [&](int64_t i0, int64_t i1) {
    for (int64_t i = i0; i < i1; ++i) {
      const float* vb = vert + (i / F) * V * 3;
      const int64_t* c = face + (i % F) * 3;
      const float* p0 = vb + c[0] * 3;
      const float* p1 = vb + c[1] * 3;
      const float* p2 = vb + c[2] * 3;
      const float a[3] = {p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]};
      const float b[3] = {p2[0] - p0[0], p2[1] - p0[1], p2[2] - p0[2]};
      float n[3];
      render::kernels::cross3(a, b, n);
      face_side[i] = n[0] * p0[0] + n[1] * p0[1] + n[2] * p0[2] > 0 ? -1.0f : 1.0f;
    }
  });
  torch::Tensor side = torch::empty(face_id.sizes(), torch::kFloat32);
  const int64_t* id = face_id.data_ptr<int64_t>();
  float* out = side.data_ptr<float>();
  at::parallel_for(0, B * pixels, 16384, [&](int64_t i0, int64_t i1) {
    for (int64_t i = i0; i < i1; ++i) out[i] = id[i] >= 0 ? face_side[(i / pixels) * F + id[i]] : 1.0f;
  });
  return side.to(in_cam.scalar_type());
}

constexpr double kMinNormalLength = 1e-8;  // the expression's clamp_min

using torch::autograd::AutogradContext;
using torch::autograd::tensor_list;

// Whether libtorch's norm kernel sums squares with fused multiply-adds: its AVX2 and AVX-512
// kernels are built with FMA, and it runs them where the CPU has AVX2 unless
// ATEN_CPU_CAPABILITY=default asks for its plain ones. (Its own answer,
// at::native::get_cpu_capability, is not exported by libtorch_cpu.so 1.13.)
bool libtorch_norm_is_fused() {
  static const bool fused = [] {
    const char* capability = std::getenv("ATEN_CPU_CAPABILITY");
    if (capability && std::string(capability) == "default") return false;
#if defined(__x86_64__) || defined(__i386__)
    return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
#else
    return false;
#endif
  }();
  return fused;
}

// Per pixel, the libtorch expression's steps in its order (lambert_intensity in the header):
// dot = n.light summed left to right, |n|^2 as libtorch's norm kernel sums it (fused
// multiply-adds or not, libtorch_norm_is_fused), num = side dot, q = num / max(|n|, 1e-8),
// lambert = max(q, 0), grey = (albedo ((1 - ambient) lambert + ambient)) covered. NaN passes
// through the clamps as it does through libtorch's.
template <typename T>
struct LambertPixel {
  T norm, clamped, num, lambert;
  LambertPixel(const T* n, T side, const T* l, bool fused) {
    const T dot = n[0] * l[0] + n[1] * l[1] + n[2] * l[2];
    norm = std::sqrt(fused ? std::fma(n[2], n[2], std::fma(n[1], n[1], n[0] * n[0])) : n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    clamped = std::isnan(norm) ? norm : std::max(norm, static_cast<T>(kMinNormalLength));
    num = side * dot;
    const T q = num / clamped;
    lambert = std::isnan(q) ? q : std::max(q, T(0));
  }
};

template <typename T>
bool finite_normal(const T* n) {
  return std::isfinite(n[0]) && std::isfinite(n[1]) && std::isfinite(n[2]);
}

// The shading constants as the expression's scalars reach a tensor of type T: albedo, ambient
// and 1 - ambient (that one computed in float, as ShadeOptions holds them).
template <typename T>
struct LambertConstants {
  T albedo, ambient, lit;
  LambertConstants(float albedo_, float ambient_) : albedo(albedo_), ambient(ambient_), lit(1 - ambient_) {}
};

class LambertFunction : public torch::autograd::Function<LambertFunction> {
 public:
  // light (3) of the image's type.
  static torch::Tensor forward(AutogradContext* ctx, const torch::Tensor& image, const torch::Tensor& side,
                               const torch::Tensor& covered, const torch::Tensor& light, double albedo, double ambient) {
    const int64_t C = image.size(3), pixels = side.numel();
    torch::Tensor out = torch::empty(side.sizes(), image.options());
    AT_DISPATCH_FLOATING_TYPES(image.scalar_type(), "lambert_intensity", [&] {
      using T = scalar_t;
      const T* n = image.data_ptr<T>();
      const T* s = side.data_ptr<T>();
      const bool* c = covered.data_ptr<bool>();
      const T* l = light.data_ptr<T>();
      const LambertConstants<T> k(static_cast<float>(albedo), static_cast<float>(ambient));
      const bool fused = libtorch_norm_is_fused();
      T* o = out.data_ptr<T>();
      at::parallel_for(0, pixels, 16384, [&](int64_t i0, int64_t i1) {
        for (int64_t i = i0; i < i1; ++i) {
          if (!c[i] && finite_normal(n + i * C)) {
            o[i] = T(0);  // what the expression gives there: a finite grey times 0
            continue;
          }
          const LambertPixel<T> p(n + i * C, s[i], l, fused);
          o[i] = (k.albedo * (p.lambert * k.lit + k.ambient)) * (c[i] ? T(1) : T(0));
        }
      });
    });
    ctx->save_for_backward({image, side, covered, light});
    ctx->saved_data["albedo"] = albedo;
    ctx->saved_data["ambient"] = ambient;
    return out;
  }

  // The expression's backward passes, step by step: relu passes where lambert > 0, the division
  // gives g / clamped to num and -g (num / clamped) / clamped to the clamp, which passes where
  // |n| >= 1e-8, and |n| gives g (n / |n|) (0 where |n| = 0).
  static tensor_list backward(AutogradContext* ctx, tensor_list grad_outputs) {
    const auto saved = ctx->get_saved_variables();
    const torch::Tensor &image = saved[0], &side = saved[1], &covered = saved[2], &light = saved[3];
    const auto albedo = static_cast<float>(ctx->saved_data["albedo"].toDouble());
    const auto ambient = static_cast<float>(ctx->saved_data["ambient"].toDouble());
    const torch::Tensor grad = grad_outputs[0].to(image.scalar_type()).contiguous();
    const int64_t C = image.size(3), pixels = side.numel();
    torch::Tensor grad_image = torch::zeros_like(image);
    AT_DISPATCH_FLOATING_TYPES(image.scalar_type(), "lambert_intensity_backward", [&] {
      using T = scalar_t;
      const T* n = image.data_ptr<T>();
      const T* s = side.data_ptr<T>();
      const bool* c = covered.data_ptr<bool>();
      const T* l = light.data_ptr<T>();
      const T* g = grad.data_ptr<T>();
      const LambertConstants<T> k(albedo, ambient);
      const bool fused = libtorch_norm_is_fused();
      T* gi = grad_image.data_ptr<T>();
      at::parallel_for(0, pixels, 16384, [&](int64_t i0, int64_t i1) {
        for (int64_t i = i0; i < i1; ++i) {
          const T* ni = n + i * C;
          // The expression's gradient there is a finite value times 0 at every step: zero
          // (up to its sign, which no later sum or product can tell).
          if (!c[i] && std::isfinite(g[i]) && finite_normal(ni)) continue;
          const LambertPixel<T> p(ni, s[i], l, fused);
          const T g_lambert = ((g[i] * (c[i] ? T(1) : T(0))) * k.albedo) * k.lit;
          const T g_q = p.lambert > 0 ? g_lambert : T(0);
          const T g_num = g_q / p.clamped;
          const T g_clamped = -g_q * ((p.num / p.clamped) / p.clamped);
          const T g_norm = p.norm >= static_cast<T>(kMinNormalLength) ? g_clamped : T(0);
          const T g_dot = g_num * s[i];
          T* go = gi + i * C;
          for (int j = 0; j < 3; ++j) go[j] = g_dot * l[j] + g_norm * (p.norm == 0 ? T(0) : ni[j] / p.norm);
        }
      });
    });
    return {grad_image, torch::Tensor(), torch::Tensor(), torch::Tensor(), torch::Tensor(), torch::Tensor()};
  }
};

}  // namespace

torch::Tensor lambert_intensity(const torch::Tensor& image, const torch::Tensor& side, const torch::Tensor& covered,
                                const Eigen::Vector3f& light, float albedo, float ambient) {
  const bool floating = image.scalar_type() == torch::kFloat32 || image.scalar_type() == torch::kFloat64;
  if (image.dim() != 4 || image.size(3) < 3 || !floating || side.dim() != 3 || image.sizes().slice(0, 3) != side.sizes() ||
      side.scalar_type() != image.scalar_type() || covered.sizes() != side.sizes() || covered.scalar_type() != torch::kBool) {
    fail(ErrorCode::kBadValue, "tracking", "",
         "the Lambert grey needs image (B,h,w,C>=3) and side (B,h,w) of one floating type and covered (B,h,w) bool, not {}, "
         "{} and {}",
         c10::str(image.sizes()), c10::str(side.sizes()), c10::str(covered.sizes()));
  }
  if (image.is_cuda()) fail(ErrorCode::kUnsupported, "tracking", "", "the Lambert grey has no CUDA kernel in this build");
  const torch::Tensor l = torch::tensor({light.x(), light.y(), light.z()}).to(image.scalar_type());
  return LambertFunction::apply(image.contiguous(), side.contiguous(), covered.contiguous(), l, static_cast<double>(albedo),
                                static_cast<double>(ambient));
}

LambertRender render_lambert(const torch::Tensor& vertices, const torch::Tensor& faces, const render::Camera& camera,
                             int height, int width, const ShadingTermOptions& options,
                             const torch::Tensor& vertex_weight) {
  const render::ShadeOptions& shade = options.shade;
  const torch::Tensor R = render::cam_from_world_rotations({camera}, 1, vertices.options())[0];  // (3,3)
  const torch::Tensor t = torch::tensor({camera.cam_from_world_translation.x(), camera.cam_from_world_translation.y(),
                                         camera.cam_from_world_translation.z()}).to(vertices.scalar_type());
  const torch::Tensor normals_in_cam = torch::matmul(render::vertex_normals(vertices, faces), R.t());  // (B,V,3)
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
  const torch::Tensor side = pixel_sides(in_cam, faces.contiguous(), r.face_id);  // (B,h,w)
  LambertRender out{
      lambert_intensity(r.image, side, r.mask, shade.light_in_cam.normalized(), shade.albedo, shade.ambient), r.mask, {}};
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
  // Loops rather than libtorch's shifted comparisons and max pool (which cost 7 ms a step for
  // 8 frames at 192x320): the map is a bool image and the square's max is separable.
  if (depth.dim() != 3 || depth.sizes() != covered.sizes()) {
    fail(ErrorCode::kBadValue, "tracking", "", "the occlusion edges need depth and coverage of one (B,h,w) shape, not {} and {}",
         c10::str(depth.sizes()), c10::str(covered.sizes()));
  }
  const torch::Tensor d = depth.detach().to(torch::kFloat32).contiguous();
  const torch::Tensor c = covered.to(torch::kBool).contiguous();
  const int64_t B = d.size(0), h = d.size(1), w = d.size(2);
  const float threshold = static_cast<float>(step);  // as a float tensor compared with a scalar does
  const float* dp = d.data_ptr<float>();
  const bool* cp = c.data_ptr<bool>();
  std::vector<uint8_t> edge(static_cast<size_t>(B * h * w), 0);
  const auto mark = [&](int64_t i, int64_t j) {
    if (cp[i] && cp[j] && std::abs(dp[i] - dp[j]) > threshold) edge[i] = edge[j] = 1;
  };
  at::parallel_for(0, B, 1, [&](int64_t b0, int64_t b1) {
    for (int64_t b = b0; b < b1; ++b) {
      for (int64_t y = 0; y < h; ++y) {
        for (int64_t x = 0; x < w; ++x) {
          const int64_t i = (b * h + y) * w + x;
          if (y + 1 < h) mark(i, i + w);
          if (x + 1 < w) mark(i, i + 1);
        }
      }
    }
  });
  const int64_t r = static_cast<int64_t>(margin);
  torch::Tensor weight = torch::empty({B, h, w}, torch::kFloat32);
  float* out = weight.data_ptr<float>();
  at::parallel_for(0, B, 1, [&](int64_t b0, int64_t b1) {
    std::vector<uint8_t> rows(static_cast<size_t>(h * w));  // the rows' dilation
    for (int64_t b = b0; b < b1; ++b) {
      const uint8_t* e = edge.data() + b * h * w;
      for (int64_t y = 0; y < h; ++y) {
        for (int64_t x = 0; x < w; ++x) {
          uint8_t any = 0;
          for (int64_t k = std::max<int64_t>(0, x - r); k <= std::min(w - 1, x + r) && !any; ++k) any = e[y * w + k];
          rows[y * w + x] = any;
        }
      }
      for (int64_t y = 0; y < h; ++y) {
        for (int64_t x = 0; x < w; ++x) {
          uint8_t any = 0;
          for (int64_t k = std::max<int64_t>(0, y - r); k <= std::min(h - 1, y + r) && !any; ++k) any = rows[k * w + x];
          out[(b * h + y) * w + x] = any ? 0.0f : 1.0f;
        }
      }
    }
  });
  return weight.to(depth.scalar_type());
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
