// CPU kernel of the soft silhouette (soft_silhouette.h): faces binned into bands of rows per
// image, each (image, band) a unit of work for at::parallel_for; inside a band every face
// visits the pixels of its bounding box grown by the blur band.
//
// Forward stores keep = prod_k (1 - p_k) per pixel. The backward needs, per pair,
// d alpha / d d_k = -keep * p_k / sigma: (1 - p_k) cancels analytically, so faces that
// saturate a pixel (p_k -> 1) need no division by a vanishing number.
#include <ATen/Parallel.h>

#if defined(__SSE2__)
#include <immintrin.h>
#endif

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "atu/render/soft_silhouette.h"

namespace atu::render::kernels {
namespace {

constexpr int kBandRows = 8;

template <typename T>
struct Face2 {
  T x[3], y[3];
  T ex[3], ey[3], inv_len2[3];  // edge k: vertex k -> vertex k+1
  T area2;                      // twice the signed area
  int64_t vertex[3];
  int x0, x1, y0, y1;           // pixel bounds, band included
};

// The nearest point of the triangle's boundary to a pixel centre, and the signed squared
// distance to it (negative inside).
template <typename T>
struct Nearest {
  T d;
  int edge;
  T t;       // position along the edge, in [0, 1]
  T dx, dy;  // pixel minus nearest point
};

template <typename T>
inline Nearest<T> signed_distance(const Face2<T>& f, T px, T py) {
  Nearest<T> n{std::numeric_limits<T>::max(), 0, 0, 0, 0};
  bool inside = f.area2 != 0;
  for (int k = 0; k < 3; ++k) {
    const T ax = px - f.x[k], ay = py - f.y[k];
    T t = (ax * f.ex[k] + ay * f.ey[k]) * f.inv_len2[k];
    t = t < 0 ? T(0) : (t > 1 ? T(1) : t);
    const T dx = ax - t * f.ex[k], dy = ay - t * f.ey[k];
    const T d2 = dx * dx + dy * dy;
    if (d2 < n.d) n = {d2, k, t, dx, dy};
    // Inside: the pixel is on the interior side of every edge.
    const T cross = f.ex[k] * ay - f.ey[k] * ax;
    if (f.area2 > 0 ? cross < 0 : cross > 0) inside = false;
  }
  if (inside) n.d = -n.d;
  return n;
}

template <typename T>
struct Setup {
  std::vector<std::vector<Face2<T>>> faces;   // per image
  std::vector<std::vector<int64_t>> offsets;  // per image: band -> first index in items
  std::vector<std::vector<int32_t>> items;    // per image: face indices by band
  int bands = 0;
};

template <typename T>
Setup<T> setup(const torch::Tensor& pixels, const torch::Tensor& valid, const torch::Tensor& faces, int height, int width,
               T band) {
  const int64_t batch = pixels.size(0), nf = faces.size(0);
  const auto p = pixels.accessor<T, 3>();
  const auto ok = valid.accessor<bool, 2>();
  const auto fi = faces.accessor<int64_t, 2>();
  Setup<T> s;
  s.bands = (height + kBandRows - 1) / kBandRows;
  s.faces.resize(static_cast<size_t>(batch));
  s.offsets.resize(static_cast<size_t>(batch));
  s.items.resize(static_cast<size_t>(batch));
  at::parallel_for(0, batch, 1, [&](int64_t b0, int64_t b1) {
    for (int64_t b = b0; b < b1; ++b) {
      auto& list = s.faces[b];
      list.reserve(static_cast<size_t>(nf));
      for (int64_t f = 0; f < nf; ++f) {
        Face2<T> face;
        bool usable = true;
        T min_x = std::numeric_limits<T>::max(), max_x = -min_x, min_y = min_x, max_y = -min_x;
        for (int k = 0; k < 3; ++k) {
          const int64_t v = fi[f][k];
          face.vertex[k] = v;
          face.x[k] = p[b][v][0];
          face.y[k] = p[b][v][1];
          usable = usable && ok[b][v] && std::isfinite(face.x[k]) && std::isfinite(face.y[k]);
          min_x = std::min(min_x, face.x[k]);
          max_x = std::max(max_x, face.x[k]);
          min_y = std::min(min_y, face.y[k]);
          max_y = std::max(max_y, face.y[k]);
        }
        if (!usable) continue;
        // Pixel centres (i + 0.5) within the grown box.
        const T lo_x = std::ceil(min_x - band - T(0.5)), hi_x = std::floor(max_x + band - T(0.5));
        const T lo_y = std::ceil(min_y - band - T(0.5)), hi_y = std::floor(max_y + band - T(0.5));
        if (hi_x < 0 || hi_y < 0 || lo_x > width - 1 || lo_y > height - 1) continue;
        face.x0 = static_cast<int>(std::max<T>(0, lo_x));
        face.x1 = static_cast<int>(std::min<T>(width - 1, hi_x));
        face.y0 = static_cast<int>(std::max<T>(0, lo_y));
        face.y1 = static_cast<int>(std::min<T>(height - 1, hi_y));
        for (int k = 0; k < 3; ++k) {
          const int n = (k + 1) % 3;
          face.ex[k] = face.x[n] - face.x[k];
          face.ey[k] = face.y[n] - face.y[k];
          const T len2 = face.ex[k] * face.ex[k] + face.ey[k] * face.ey[k];
          face.inv_len2[k] = len2 > 0 ? T(1) / len2 : T(0);
        }
        face.area2 = face.ex[0] * (face.y[2] - face.y[0]) - face.ey[0] * (face.x[2] - face.x[0]);
        list.push_back(face);
      }
      // Counting sort of faces into bands.
      auto& offsets = s.offsets[b];
      offsets.assign(static_cast<size_t>(s.bands) + 1, 0);
      for (const auto& face : list) {
        for (int band_index = face.y0 / kBandRows; band_index <= face.y1 / kBandRows; ++band_index) offsets[band_index + 1]++;
      }
      for (int i = 0; i < s.bands; ++i) offsets[i + 1] += offsets[i];
      auto& items = s.items[b];
      items.resize(static_cast<size_t>(offsets[s.bands]));
      std::vector<int64_t> cursor(offsets.begin(), offsets.end() - 1);
      for (size_t i = 0; i < list.size(); ++i) {
        for (int band_index = list[i].y0 / kBandRows; band_index <= list[i].y1 / kBandRows; ++band_index) {
          items[cursor[band_index]++] = static_cast<int32_t>(i);
        }
      }
    }
  });
  return s;
}

// x-range of the triangle within the horizontal strip [y0, y1] (empty: lo > hi).
template <typename T>
inline void strip_extent(const Face2<T>& f, T y0, T y1, T& lo, T& hi) {
  lo = std::numeric_limits<T>::max();
  hi = -lo;
  for (int k = 0; k < 3; ++k) {
    const T ax = f.x[k], ay = f.y[k], bx = f.x[(k + 1) % 3], by = f.y[(k + 1) % 3];
    const T ymin = std::min(ay, by), ymax = std::max(ay, by);
    const T c0 = std::max(ymin, y0), c1 = std::min(ymax, y1);
    if (c0 > c1) continue;
    if (ay == by) {
      lo = std::min(lo, std::min(ax, bx));
      hi = std::max(hi, std::max(ax, bx));
      continue;
    }
    const T xa = ax + (c0 - ay) * (bx - ax) / (by - ay), xb = ax + (c1 - ay) * (bx - ax) / (by - ay);
    lo = std::min(lo, std::min(xa, xb));
    hi = std::max(hi, std::max(xa, xb));
  }
}

// Calls span(b, y, face, x0, x1) for every face and row where some pixel of [x0, x1] may lie
// within the band, in parallel over (image, band of rows); one thread per (image, band).
template <typename T, typename Span>
void for_each_span(const Setup<T>& s, int64_t batch, int height, T band2, const Span& span) {
  const T band = std::sqrt(std::max(band2, T(0)));
  at::parallel_for(0, batch * s.bands, 1, [&](int64_t w0, int64_t w1) {
    for (int64_t work = w0; work < w1; ++work) {
      const int64_t b = work / s.bands;
      const int band_index = static_cast<int>(work % s.bands);
      const int row0 = band_index * kBandRows, row1 = std::min(height, row0 + kBandRows);
      const auto& faces = s.faces[b];
      for (int64_t i = s.offsets[b][band_index]; i < s.offsets[b][band_index + 1]; ++i) {
        const Face2<T>& f = faces[s.items[b][i]];
        const int y0 = std::max(f.y0, row0), y1 = std::min(f.y1, row1 - 1);
        for (int y = y0; y <= y1; ++y) {
          const T py = y + T(0.5);
          // Only pixels within the band of the triangle's part near this row can qualify.
          T lo, hi;
          strip_extent(f, py - band, py + band, lo, hi);
          if (lo > hi) continue;
          const int x0 = std::max(f.x0, static_cast<int>(std::ceil(lo - band - T(0.5))));
          const int x1 = std::min(f.x1, static_cast<int>(std::floor(hi + band - T(0.5))));
          if (x0 <= x1) span(b, y, f, x0, x1);
        }
      }
    }
  });
}

#if defined(__SSE2__)
// Four pixels of one row at once with SSE2 (every x86-64 CPU has it; Eigen's select() on
// arrays falls back to scalar code, hence intrinsics).
struct NearestLanes {
  __m128 d, t, dx, dy, edge;
};

inline __m128 select(__m128 mask, __m128 a, __m128 b) { return _mm_or_ps(_mm_and_ps(mask, a), _mm_andnot_ps(mask, b)); }

// exp for x <= 88 (Cephes' single-precision polynomial: about 1 ulp over the range used).
inline __m128 exp_lanes(__m128 x) {
  x = _mm_max_ps(x, _mm_set1_ps(-87.0f));
  const __m128 fx = _mm_add_ps(_mm_mul_ps(x, _mm_set1_ps(1.44269504088896341f)), _mm_set1_ps(0.5f));
  __m128i n = _mm_cvttps_epi32(fx);
  __m128 nf = _mm_cvtepi32_ps(n);
  const __m128 too_big = _mm_cmpgt_ps(nf, fx);  // floor for negative values
  nf = _mm_sub_ps(nf, _mm_and_ps(too_big, _mm_set1_ps(1.0f)));
  n = _mm_cvttps_epi32(nf);
  x = _mm_sub_ps(x, _mm_mul_ps(nf, _mm_set1_ps(0.693359375f)));
  x = _mm_sub_ps(x, _mm_mul_ps(nf, _mm_set1_ps(-2.12194440e-4f)));
  __m128 y = _mm_set1_ps(1.9875691500e-4f);
  y = _mm_add_ps(_mm_mul_ps(y, x), _mm_set1_ps(1.3981999507e-3f));
  y = _mm_add_ps(_mm_mul_ps(y, x), _mm_set1_ps(8.3334519073e-3f));
  y = _mm_add_ps(_mm_mul_ps(y, x), _mm_set1_ps(4.1665795894e-2f));
  y = _mm_add_ps(_mm_mul_ps(y, x), _mm_set1_ps(1.6666665459e-1f));
  y = _mm_add_ps(_mm_mul_ps(y, x), _mm_set1_ps(5.0000001201e-1f));
  y = _mm_add_ps(_mm_mul_ps(_mm_mul_ps(y, x), x), _mm_add_ps(x, _mm_set1_ps(1.0f)));
  const __m128i pow2 = _mm_slli_epi32(_mm_add_epi32(n, _mm_set1_epi32(127)), 23);
  return _mm_mul_ps(y, _mm_castsi128_ps(pow2));
}

inline NearestLanes signed_distance_lanes(const Face2<float>& f, __m128 px, float py) {
  NearestLanes n;
  n.d = _mm_set1_ps(std::numeric_limits<float>::max());
  n.t = n.dx = n.dy = n.edge = _mm_setzero_ps();
  __m128 inside = f.area2 != 0 ? _mm_castsi128_ps(_mm_set1_epi32(-1)) : _mm_setzero_ps();
  const __m128 zero = _mm_setzero_ps(), one = _mm_set1_ps(1.0f);
  for (int k = 0; k < 3; ++k) {
    const __m128 ax = _mm_sub_ps(px, _mm_set1_ps(f.x[k]));
    const __m128 ay = _mm_set1_ps(py - f.y[k]);
    const __m128 ex = _mm_set1_ps(f.ex[k]), ey = _mm_set1_ps(f.ey[k]);
    __m128 t = _mm_mul_ps(_mm_add_ps(_mm_mul_ps(ax, ex), _mm_mul_ps(ay, ey)), _mm_set1_ps(f.inv_len2[k]));
    t = _mm_min_ps(_mm_max_ps(t, zero), one);
    const __m128 dx = _mm_sub_ps(ax, _mm_mul_ps(t, ex));
    const __m128 dy = _mm_sub_ps(ay, _mm_mul_ps(t, ey));
    const __m128 d2 = _mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy));
    const __m128 closer = _mm_cmplt_ps(d2, n.d);
    n.d = select(closer, d2, n.d);
    n.t = select(closer, t, n.t);
    n.dx = select(closer, dx, n.dx);
    n.dy = select(closer, dy, n.dy);
    n.edge = select(closer, _mm_set1_ps(static_cast<float>(k)), n.edge);
    const __m128 cross = _mm_sub_ps(_mm_mul_ps(ex, ay), _mm_mul_ps(ey, ax));
    inside = _mm_and_ps(inside, f.area2 > 0 ? _mm_cmpge_ps(cross, zero) : _mm_cmple_ps(cross, zero));
  }
  n.d = select(inside, _mm_sub_ps(zero, n.d), n.d);
  return n;
}

inline float lane_sum(__m128 v) {
  alignas(16) float a[4];
  _mm_store_ps(a, v);
  return (a[0] + a[1]) + (a[2] + a[3]);
}
#endif

// Below this, prod(1 - p) changes alpha by less than 1e-6 whatever faces remain, and the
// pixel's gradient (proportional to it) is negligible.
template <typename T>
constexpr T kSaturated = T(1e-6);

// Forward over one span of a row: keep[x] *= 1 - p = sigmoid(d / sigma) = u / (1 + u),
// u = exp(d / sigma) <= 1/eps - 1. Generic scalar version; float uses SSE lanes below.
template <typename T>
void forward_pixel(T* keep, const Face2<T>& f, T px, T py, T band2, T inv_sigma) {
  if (*keep < kSaturated<T>) return;
  const Nearest<T> n = signed_distance(f, px, py);
  if (n.d > band2) return;
  const T u = std::exp(n.d * inv_sigma);
  *keep *= u / (1 + u);
}

template <typename T>
void forward_span(T* row, const Face2<T>& f, int y, int x0, int x1, T band2, T inv_sigma) {
  for (int x = x0; x <= x1; ++x) forward_pixel(row + x, f, x + T(0.5), y + T(0.5), band2, inv_sigma);
}

#if defined(__SSE2__)
template <>
void forward_span<float>(float* row, const Face2<float>& f, int y, int x0, int x1, float band2, float inv_sigma) {
  const float py = y + 0.5f;
  const __m128 offsets = _mm_set_ps(3.5f, 2.5f, 1.5f, 0.5f);
  const __m128 saturated = _mm_set1_ps(kSaturated<float>), band = _mm_set1_ps(band2), scale = _mm_set1_ps(inv_sigma);
  const __m128 one = _mm_set1_ps(1.0f);
  int x = x0;
  for (; x + 3 <= x1; x += 4) {
    const __m128 keep = _mm_loadu_ps(row + x);
    const __m128 live = _mm_cmpge_ps(keep, saturated);
    if (_mm_movemask_ps(live) == 0) continue;
    const NearestLanes n = signed_distance_lanes(f, _mm_add_ps(offsets, _mm_set1_ps(static_cast<float>(x))), py);
    const __m128 use = _mm_and_ps(live, _mm_cmple_ps(n.d, band));
    if (_mm_movemask_ps(use) == 0) continue;
    const __m128 u = exp_lanes(_mm_mul_ps(_mm_min_ps(n.d, band), scale));
    const __m128 factor = _mm_div_ps(u, _mm_add_ps(one, u));
    _mm_storeu_ps(row + x, select(use, _mm_mul_ps(keep, factor), keep));
  }
  for (; x <= x1; ++x) forward_pixel(row + x, f, x + 0.5f, py, band2, inv_sigma);  // the tail: never past the row
}
#endif

// Backward over one span: grad_row / keep_row point at the row's first pixel, grad_image at
// this image's (V,2) gradient buffer. Per pair d alpha / d d = -keep p / sigma, and
// d = +-|q - c|^2 with c = a + t (b - a): d d / d a = -+2 (q - c)(1 - t), d d / d b = -+2 (q - c) t.
template <typename T>
void add_edge(T* grad_image, const Face2<T>& f, int edge, T gx_a, T gy_a, T gx_b, T gy_b) {
  T* ga = grad_image + f.vertex[edge] * 2;
  T* gb = grad_image + f.vertex[(edge + 1) % 3] * 2;
  ga[0] += gx_a;
  ga[1] += gy_a;
  gb[0] += gx_b;
  gb[1] += gy_b;
}

template <typename T>
void backward_pixel(const T* grad, const T* keep, T* grad_image, const Face2<T>& f, T px, T py, T band2, T inv_sigma) {
  if (*grad == 0 || *keep < kSaturated<T>) return;
  const Nearest<T> n = signed_distance(f, px, py);
  if (n.d > band2) return;
  const T u = std::exp(n.d * inv_sigma);
  const T grad_d = -*grad * *keep * (1 / (1 + u)) * inv_sigma;
  const T scale = -2 * (n.d < 0 ? T(-1) : T(1)) * grad_d;
  add_edge(grad_image, f, n.edge, scale * n.dx * (1 - n.t), scale * n.dy * (1 - n.t), scale * n.dx * n.t, scale * n.dy * n.t);
}

template <typename T>
void backward_span(const T* grad_row, const T* keep_row, T* grad_image, const Face2<T>& f, int y, int x0, int x1, T band2,
                   T inv_sigma) {
  for (int x = x0; x <= x1; ++x) {
    backward_pixel(grad_row + x, keep_row + x, grad_image, f, x + T(0.5), y + T(0.5), band2, inv_sigma);
  }
}

#if defined(__SSE2__)
template <>
void backward_span<float>(const float* grad_row, const float* keep_row, float* grad_image, const Face2<float>& f, int y,
                          int x0, int x1, float band2, float inv_sigma) {
  const float py = y + 0.5f;
  const __m128 offsets = _mm_set_ps(3.5f, 2.5f, 1.5f, 0.5f);
  const __m128 saturated = _mm_set1_ps(kSaturated<float>), band = _mm_set1_ps(band2), scale_sigma = _mm_set1_ps(inv_sigma);
  const __m128 zero = _mm_setzero_ps(), one = _mm_set1_ps(1.0f), two = _mm_set1_ps(2.0f);
  int x = x0;
  for (; x + 3 <= x1; x += 4) {
    const __m128 up = _mm_loadu_ps(grad_row + x), kp = _mm_loadu_ps(keep_row + x);
    const __m128 live = _mm_and_ps(_mm_cmpneq_ps(up, zero), _mm_cmpge_ps(kp, saturated));
    if (_mm_movemask_ps(live) == 0) continue;
    const NearestLanes n = signed_distance_lanes(f, _mm_add_ps(offsets, _mm_set1_ps(static_cast<float>(x))), py);
    const __m128 use = _mm_and_ps(live, _mm_cmple_ps(n.d, band));
    if (_mm_movemask_ps(use) == 0) continue;
    const __m128 u = exp_lanes(_mm_mul_ps(_mm_min_ps(n.d, band), scale_sigma));
    const __m128 p = _mm_div_ps(one, _mm_add_ps(one, u));
    // scale = -2 sign(d) grad_d with grad_d = -up keep p / sigma: = 2 sign(d) up keep p / sigma.
    const __m128 magnitude = _mm_mul_ps(_mm_mul_ps(_mm_mul_ps(two, up), _mm_mul_ps(kp, p)), scale_sigma);
    const __m128 signed_magnitude = select(_mm_cmplt_ps(n.d, zero), _mm_sub_ps(zero, magnitude), magnitude);
    const __m128 scale = _mm_and_ps(use, signed_magnitude);
    const __m128 sx = _mm_mul_ps(scale, n.dx), sy = _mm_mul_ps(scale, n.dy);
    const __m128 rest = _mm_sub_ps(one, n.t);
    for (int e = 0; e < 3; ++e) {
      const __m128 on = _mm_and_ps(use, _mm_cmpeq_ps(n.edge, _mm_set1_ps(static_cast<float>(e))));
      if (_mm_movemask_ps(on) == 0) continue;
      add_edge(grad_image, f, e, lane_sum(_mm_and_ps(on, _mm_mul_ps(sx, rest))), lane_sum(_mm_and_ps(on, _mm_mul_ps(sy, rest))),
               lane_sum(_mm_and_ps(on, _mm_mul_ps(sx, n.t))), lane_sum(_mm_and_ps(on, _mm_mul_ps(sy, n.t))));
    }
  }
  for (; x <= x1; ++x) backward_pixel(grad_row + x, keep_row + x, grad_image, f, x + 0.5f, py, band2, inv_sigma);
}
#endif

template <typename T>
T band_squared(double sigma, double epsilon) {
  // p = sigmoid(-d / sigma) >= epsilon  <=>  d <= sigma * ln(1 / epsilon - 1).
  return static_cast<T>(sigma * std::log(1.0 / epsilon - 1.0));
}

}  // namespace

std::vector<torch::Tensor> soft_silhouette_forward_cpu(const torch::Tensor& pixels, const torch::Tensor& valid,
                                                       const torch::Tensor& faces, int height, int width, double sigma,
                                                       double epsilon) {
  const int64_t batch = pixels.size(0);
  torch::Tensor keep = torch::ones({batch, height, width}, pixels.options());
  AT_DISPATCH_FLOATING_TYPES(pixels.scalar_type(), "soft_silhouette_forward_cpu", [&] {
    using T = scalar_t;
    const T band2 = band_squared<T>(sigma, epsilon);
    const Setup<T> s = setup<T>(pixels, valid, faces, height, width, std::sqrt(std::max(band2, T(0))));
    T* k = keep.data_ptr<T>();
    const T inv_sigma = static_cast<T>(1.0 / sigma);
    const int64_t image = static_cast<int64_t>(height) * width;
    for_each_span<T>(s, batch, height, band2, [&](int64_t b, int y, const Face2<T>& f, int x0, int x1) {
      forward_span(k + b * image + static_cast<int64_t>(y) * width, f, y, x0, x1, band2, inv_sigma);
    });
  });
  return {1 - keep, keep};
}

torch::Tensor soft_silhouette_backward_cpu(const torch::Tensor& grad_alpha, const torch::Tensor& keep, const torch::Tensor& pixels,
                                           const torch::Tensor& valid, const torch::Tensor& faces, double sigma,
                                           double epsilon) {
  const int64_t batch = pixels.size(0), nv = pixels.size(1);
  const int height = static_cast<int>(keep.size(1)), width = static_cast<int>(keep.size(2));
  torch::Tensor grad = torch::zeros_like(pixels);
  AT_DISPATCH_FLOATING_TYPES(pixels.scalar_type(), "soft_silhouette_backward_cpu", [&] {
    using T = scalar_t;
    const T band2 = band_squared<T>(sigma, epsilon);
    const Setup<T> s = setup<T>(pixels, valid, faces, height, width, std::sqrt(std::max(band2, T(0))));
    const T* g = grad_alpha.data_ptr<T>();
    const T* k = keep.data_ptr<T>();
    const T inv_sigma = static_cast<T>(1.0 / sigma);
    // One gradient buffer per thread: faces of different bands share vertices.
    std::vector<std::vector<T>> partial(static_cast<size_t>(at::get_num_threads()));
    const int64_t image = static_cast<int64_t>(height) * width;
    for_each_span<T>(s, batch, height, band2, [&](int64_t b, int y, const Face2<T>& f, int x0, int x1) {
      auto& buffer = partial[static_cast<size_t>(at::get_thread_num())];
      if (buffer.empty()) buffer.assign(static_cast<size_t>(batch * nv * 2), T(0));
      const int64_t row = b * image + static_cast<int64_t>(y) * width;
      backward_span(g + row, k + row, buffer.data() + b * nv * 2, f, y, x0, x1, band2, inv_sigma);
    });
    T* out = grad.data_ptr<T>();
    for (const auto& buffer : partial) {
      if (buffer.empty()) continue;
      for (size_t i = 0; i < buffer.size(); ++i) out[i] += buffer[i];
    }
  });
  return grad;
}

}  // namespace atu::render::kernels
