// CPU kernel of interpolate (interpolate.h). Barycentrics are recomputed from the projected
// vertices exactly as the rasterizer computes them (screen-space edge functions, then the
// perspective correction b_k = (l_k / z_k) / sum_j (l_j / z_j)), so that their derivatives
// with respect to pixel positions and depths can be written down:
//   d b_k / d q_m = (delta_km - b_k) / Q,  q_m = l_m / z_m,  Q = sum q
//   l_m = E_m / A,  E_m = cross(v_{m+1} - p, v_{m+2} - p),  A = sum E.
// Faces cut by the near plane use the rasterizer's barycentrics and pass no gradient to
// positions. Work is split over images (when there are enough) or over rows, with
// per-thread gradient buffers where work items share vertices.
#include <ATen/Parallel.h>

#include <vector>

#include "atu/render/interpolate.h"

namespace atu::render::kernels {
namespace {

constexpr int kRowsPerItem = 16;

template <typename T>
struct Corner {
  int64_t v[3];
  T l[3];      // screen-space barycentrics
  T z[3];      // depths
  T b[3];      // perspective-correct barycentrics
  T area2 = 0;
  T q_sum = 0;
  bool differentiable = false;
};

template <typename T>
Corner<T> corner(const T* px, const T* depth, const int64_t* face, const float* raster_bary, T x, T y, T near) {
  Corner<T> c;
  T vx[3], vy[3];
  bool in_front = true;
  for (int k = 0; k < 3; ++k) {
    c.v[k] = face[k];
    vx[k] = px[face[k] * 2];
    vy[k] = px[face[k] * 2 + 1];
    c.z[k] = depth[face[k]];
    in_front = in_front && c.z[k] >= near;
  }
  c.area2 = (vx[1] - vx[0]) * (vy[2] - vy[0]) - (vx[2] - vx[0]) * (vy[1] - vy[0]);
  if (in_front && c.area2 != 0) {
    for (int k = 0; k < 3; ++k) {
      const int i = (k + 1) % 3, j = (k + 2) % 3;
      c.l[k] = ((vx[i] - x) * (vy[j] - y) - (vy[i] - y) * (vx[j] - x)) / c.area2;
    }
    T q[3];
    for (int k = 0; k < 3; ++k) {
      q[k] = c.l[k] / c.z[k];
      c.q_sum += q[k];
    }
    if (c.q_sum != 0) {
      for (int k = 0; k < 3; ++k) c.b[k] = q[k] / c.q_sum;
      c.differentiable = true;
      return c;
    }
  }
  for (int k = 0; k < 3; ++k) c.b[k] = static_cast<T>(raster_bary[k]);
  return c;
}

}  // namespace

torch::Tensor interpolate_forward_cpu(const torch::Tensor& pixels, const torch::Tensor& depth, const torch::Tensor& faces,
                                      const torch::Tensor& face_id, const torch::Tensor& raster_bary,
                                      const torch::Tensor& attributes, double near) {
  const int64_t batch = face_id.size(0), height = face_id.size(1), width = face_id.size(2);
  const int64_t nv = pixels.size(1), channels = attributes.size(2);
  const bool shared = attributes.size(0) == 1;
  torch::Tensor image = torch::zeros({batch, height, width, channels}, attributes.options());
  const torch::Tensor bary32 = raster_bary.to(torch::kFloat32).contiguous();
  AT_DISPATCH_FLOATING_TYPES(attributes.scalar_type(), "interpolate_forward_cpu", [&] {
    using T = scalar_t;
    const T* px = pixels.data_ptr<T>();
    const T* dz = depth.data_ptr<T>();
    const T* attr = attributes.data_ptr<T>();
    const int64_t* fi = faces.data_ptr<int64_t>();
    const int64_t* ids = face_id.data_ptr<int64_t>();
    const float* rb = bary32.data_ptr<float>();
    T* out = image.data_ptr<T>();
    at::parallel_for(0, batch * height, kRowsPerItem, [&](int64_t r0, int64_t r1) {
      for (int64_t row = r0; row < r1; ++row) {
        const int64_t b = row / height, y = row % height;
        for (int64_t x = 0; x < width; ++x) {
          const int64_t pixel = row * width + x;
          const int64_t f = ids[pixel];
          if (f < 0) continue;
          const Corner<T> c = corner<T>(px + b * nv * 2, dz + b * nv, fi + f * 3, rb + pixel * 3, x + T(0.5), y + T(0.5),
                                        static_cast<T>(near));
          const T* a = attr + (shared ? 0 : b) * nv * channels;
          T* o = out + pixel * channels;
          for (int k = 0; k < 3; ++k) {
            const T* av = a + c.v[k] * channels;
            for (int64_t ch = 0; ch < channels; ++ch) o[ch] += c.b[k] * av[ch];
          }
        }
      }
    });
  });
  return image;
}

std::vector<torch::Tensor> interpolate_backward_cpu(const torch::Tensor& grad_image, const torch::Tensor& pixels,
                                                    const torch::Tensor& depth, const torch::Tensor& faces,
                                                    const torch::Tensor& face_id, const torch::Tensor& raster_bary,
                                                    const torch::Tensor& attributes, double near) {
  const int64_t batch = face_id.size(0), height = face_id.size(1), width = face_id.size(2);
  const int64_t nv = pixels.size(1), channels = attributes.size(2);
  const bool shared = attributes.size(0) == 1;
  torch::Tensor grad_pixels = torch::zeros_like(pixels), grad_depth = torch::zeros_like(depth),
                grad_attr = torch::zeros_like(attributes);
  const torch::Tensor bary32 = raster_bary.to(torch::kFloat32).contiguous();
  AT_DISPATCH_FLOATING_TYPES(attributes.scalar_type(), "interpolate_backward_cpu", [&] {
    using T = scalar_t;
    const T* px = pixels.data_ptr<T>();
    const T* dz = depth.data_ptr<T>();
    const T* attr = attributes.data_ptr<T>();
    const T* g = grad_image.data_ptr<T>();
    const int64_t* fi = faces.data_ptr<int64_t>();
    const int64_t* ids = face_id.data_ptr<int64_t>();
    const float* rb = bary32.data_ptr<float>();

    // Per image when there are enough images (no two threads touch one image's vertices),
    // otherwise per block of rows with private buffers added up at the end.
    const int threads = at::get_num_threads();
    const bool per_image = batch >= threads && !shared;
    struct Buffers {
      std::vector<T> pixels, depth, attr;
    };
    std::vector<Buffers> partial(per_image ? 0 : static_cast<size_t>(threads));
    const T near_t = static_cast<T>(near);

    auto process_row = [&](int64_t row, T* gp, T* gd, T* ga) {
      const int64_t b = row / height, y = row % height;
      const T* pb = px + b * nv * 2;
      const T* db = dz + b * nv;
      const T* a = attr + (shared ? 0 : b) * nv * channels;
      T* gpb = gp + b * nv * 2;
      T* gdb = gd + b * nv;
      T* gab = ga + (shared ? 0 : b) * nv * channels;
      for (int64_t x = 0; x < width; ++x) {
        const int64_t pixel = row * width + x;
        const int64_t f = ids[pixel];
        if (f < 0) continue;
        const T* gpix = g + pixel * channels;
        const Corner<T> c = corner<T>(pb, db, fi + f * 3, rb + pixel * 3, x + T(0.5), y + T(0.5), near_t);
        T dot[3];  // d loss / d b_k = grad . attribute_k
        for (int k = 0; k < 3; ++k) {
          const T* av = a + c.v[k] * channels;
          T* gv = gab + c.v[k] * channels;
          T s = 0;
          for (int64_t ch = 0; ch < channels; ++ch) {
            s += gpix[ch] * av[ch];
            gv[ch] += c.b[k] * gpix[ch];
          }
          dot[k] = s;
        }
        if (!c.differentiable) continue;
        const T mean = dot[0] * c.b[0] + dot[1] * c.b[1] + dot[2] * c.b[2];
        T grad_l[3];
        for (int m = 0; m < 3; ++m) {
          const T grad_q = (dot[m] - mean) / c.q_sum;
          grad_l[m] = grad_q / c.z[m];
          gdb[c.v[m]] -= grad_q * c.l[m] / (c.z[m] * c.z[m]);
        }
        // d l_m / d v_j = (d E_m / d v_j - l_m d A / d v_j) / A, with E_m = cross(v_{m+1} - p, v_{m+2} - p).
        T vx[3], vy[3];
        for (int k = 0; k < 3; ++k) {
          vx[k] = pb[c.v[k] * 2];
          vy[k] = pb[c.v[k] * 2 + 1];
        }
        const T pxc = x + T(0.5), pyc = y + T(0.5);
        T grad_v[3][2] = {{0, 0}, {0, 0}, {0, 0}};
        // d A / d v: A = cross(v1 - v0, v2 - v0).
        T da[3][2];
        da[1][0] = vy[2] - vy[0];
        da[1][1] = -(vx[2] - vx[0]);
        da[2][0] = -(vy[1] - vy[0]);
        da[2][1] = vx[1] - vx[0];
        da[0][0] = -(da[1][0] + da[2][0]);
        da[0][1] = -(da[1][1] + da[2][1]);
        T sum_gl_l = 0;
        for (int m = 0; m < 3; ++m) sum_gl_l += grad_l[m] * c.l[m];
        for (int m = 0; m < 3; ++m) {
          const int i = (m + 1) % 3, j = (m + 2) % 3;
          const T ax = vx[i] - pxc, ay = vy[i] - pyc, bx = vx[j] - pxc, by = vy[j] - pyc;
          // cross(a, b) = ax by - ay bx: d/d a = (by, -bx), d/d b = (-ay, ax).
          grad_v[i][0] += grad_l[m] * by / c.area2;
          grad_v[i][1] += grad_l[m] * -bx / c.area2;
          grad_v[j][0] += grad_l[m] * -ay / c.area2;
          grad_v[j][1] += grad_l[m] * ax / c.area2;
        }
        for (int k = 0; k < 3; ++k) {
          gpb[c.v[k] * 2] += grad_v[k][0] - sum_gl_l * da[k][0] / c.area2;
          gpb[c.v[k] * 2 + 1] += grad_v[k][1] - sum_gl_l * da[k][1] / c.area2;
        }
      }
    };

    T* gp_out = grad_pixels.data_ptr<T>();
    T* gd_out = grad_depth.data_ptr<T>();
    T* ga_out = grad_attr.data_ptr<T>();
    if (per_image) {
      at::parallel_for(0, batch, 1, [&](int64_t b0, int64_t b1) {
        for (int64_t b = b0; b < b1; ++b) {
          for (int64_t y = 0; y < height; ++y) process_row(b * height + y, gp_out, gd_out, ga_out);
        }
      });
    } else {
      at::parallel_for(0, batch * height, kRowsPerItem, [&](int64_t r0, int64_t r1) {
        Buffers& buf = partial[static_cast<size_t>(at::get_thread_num())];
        if (buf.pixels.empty()) {
          buf.pixels.assign(static_cast<size_t>(grad_pixels.numel()), T(0));
          buf.depth.assign(static_cast<size_t>(grad_depth.numel()), T(0));
          buf.attr.assign(static_cast<size_t>(grad_attr.numel()), T(0));
        }
        for (int64_t row = r0; row < r1; ++row) process_row(row, buf.pixels.data(), buf.depth.data(), buf.attr.data());
      });
      for (const Buffers& buf : partial) {
        if (buf.pixels.empty()) continue;
        for (size_t i = 0; i < buf.pixels.size(); ++i) gp_out[i] += buf.pixels[i];
        for (size_t i = 0; i < buf.depth.size(); ++i) gd_out[i] += buf.depth[i];
        for (size_t i = 0; i < buf.attr.size(); ++i) ga_out[i] += buf.attr[i];
      }
    }
  });
  return {grad_pixels, grad_depth, grad_attr};
}

}  // namespace atu::render::kernels
