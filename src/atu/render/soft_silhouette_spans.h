// The soft silhouette's loops over a band of rows (soft_silhouette_cpu.cpp): the spans of
// rows each face may reach, and the pixels of a span, written once over a lane type L so
// that the SSE2 build (4 lanes, every x86-64 CPU) and the AVX2 translation unit (8 lanes,
// compiled with -mavx2 and entered only when the CPU has AVX2) share one source.
// Handwritten because no packaged library vectorises this: the (pixel, face) pairs within the
// blur band are what the soft silhouette costs, and a span of a row is a few lane widths long.
//
// A span's last window is shifted back to end at the span's last pixel (or starts at the row's
// first pixel) and its lanes before the first unprocessed pixel are masked off: no scalar tail,
// so every pixel of a span goes through the same arithmetic whatever the lane width, and the
// forward pass is identical to the last bit between the SSE2 and AVX2 paths. The window never
// leaves the row, and the row belongs to the calling thread's band of rows.
//
// Only for translation units that include it; its functions have internal linkage so that
// each ISA's copy stays in the translation unit compiled for it.
#pragma once

#if defined(__SSE2__)
#include <immintrin.h>
#endif

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

namespace atu::render::kernels {

// One face projected to pixels, with what the distance needs precomputed. Plain data: it is
// passed between the baseline and the AVX2 translation units.
template <typename T>
struct Face2 {
  T x[3], y[3];
  T ex[3], ey[3], inv_len2[3];  // edge k: vertex k -> vertex k+1
  T area2;                      // twice the signed area
  int64_t vertex[3];
  int x0, x1, y0, y1;           // pixel bounds, band included
};

// Below this, prod(1 - p) changes alpha by less than 1e-6 whatever faces remain, and the
// pixel's gradient (proportional to it) is negligible.
template <typename T>
constexpr T kSaturated = T(1e-6);

// One unit of the kernels' parallel work: a band of rows of one image. `faces` are the image's
// faces, `items` the indices of the `count` faces that reach rows [row0, row1) of an image
// `width` pixels wide; band is the blur band's radius in pixels, band2 its square.
// next_live / last_live (H,W) of the image, or null where every pixel is to be visited: per
// pixel the column of the first pixel at or after it (width if none) and of the last at or
// before it (-1 if none) on its row that the pass must visit. A row span with none is left out;
// with `narrow` a span is also cut to its first and last such pixel (the forward pass, whose
// pixels do not depend on which lane they are in; the backward's lane sums do, so it only
// leaves spans out).
template <typename T>
struct BandOfRows {
  const Face2<T>* faces;
  const int32_t* items;
  int64_t count;
  int row0, row1, width;
  T band, band2, inv_sigma;
  const int32_t* next_live;
  const int32_t* last_live;
  bool narrow;
};

namespace {

// Adds a pair's gradient to the two vertices of the edge its nearest point lies on.
template <typename T>
inline void add_edge(T* grad_image, const Face2<T>& f, int edge, T gx_a, T gy_a, T gx_b, T gy_b) {
  T* ga = grad_image + f.vertex[edge] * 2;
  T* gb = grad_image + f.vertex[(edge + 1) % 3] * 2;
  ga[0] += gx_a;
  ga[1] += gy_a;
  gb[0] += gx_b;
  gb[1] += gy_b;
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

// Calls span(y, x0, x1) for every row of the band where some pixel of [x0, x1] may lie within
// the blur band of the face and is one the pass must visit (BandOfRows::next_live).
template <typename T, typename Span>
inline void for_each_row_span(const Face2<T>& f, const BandOfRows<T>& b, const Span& span) {
  const int y0 = std::max(f.y0, b.row0), y1 = std::min(f.y1, b.row1 - 1);
  for (int y = y0; y <= y1; ++y) {
    const int64_t row = static_cast<int64_t>(y) * b.width;
    // No pixel to visit anywhere in the face's box on this row: nothing to compute.
    if (b.next_live && b.next_live[row + f.x0] > f.x1) continue;
    const T py = y + T(0.5);
    // Only pixels within the band of the triangle's part near this row can qualify.
    T lo, hi;
    strip_extent(f, py - b.band, py + b.band, lo, hi);
    if (lo > hi) continue;
    int x0 = std::max(f.x0, static_cast<int>(std::ceil(lo - b.band - T(0.5))));
    int x1 = std::min(f.x1, static_cast<int>(std::floor(hi + b.band - T(0.5))));
    if (x0 > x1) continue;
    if (b.next_live) {
      const int first = b.next_live[row + x0];
      if (first > x1) continue;
      if (b.narrow) {
        x0 = first;
        x1 = b.last_live[row + x1];
      }
    }
    span(y, x0, x1);
  }
}

// Calls span(y, face, x0, x1) for the band's faces, face after face, and their rows' spans.
template <typename T, typename Span>
inline void for_each_span_in_band(const BandOfRows<T>& b, const Span& span) {
  for (int64_t i = 0; i < b.count; ++i) {
    const Face2<T>& f = b.faces[b.items[i]];
    for_each_row_span(f, b, [&](int y, int x0, int x1) { span(y, f, x0, x1); });
  }
}

#if defined(__SSE2__)
struct Sse2Lanes {
  using V = __m128;
  using I = __m128i;
  static constexpr int kWidth = 4;
  static V set1(float a) { return _mm_set1_ps(a); }
  static V zero() { return _mm_setzero_ps(); }
  static V iota() { return _mm_set_ps(3.0f, 2.0f, 1.0f, 0.0f); }
  static V all_ones() { return _mm_castsi128_ps(_mm_set1_epi32(-1)); }
  static V load(const float* p) { return _mm_loadu_ps(p); }
  static void store(float* p, V a) { _mm_storeu_ps(p, a); }
  static V add(V a, V b) { return _mm_add_ps(a, b); }
  static V sub(V a, V b) { return _mm_sub_ps(a, b); }
  static V mul(V a, V b) { return _mm_mul_ps(a, b); }
  static V div(V a, V b) { return _mm_div_ps(a, b); }
  static V min(V a, V b) { return _mm_min_ps(a, b); }
  static V max(V a, V b) { return _mm_max_ps(a, b); }
  static V bit_and(V a, V b) { return _mm_and_ps(a, b); }
  static V bit_or(V a, V b) { return _mm_or_ps(a, b); }
  static V and_not(V mask, V b) { return _mm_andnot_ps(mask, b); }  // ~mask & b
  static V lt(V a, V b) { return _mm_cmplt_ps(a, b); }
  static V le(V a, V b) { return _mm_cmple_ps(a, b); }
  static V ge(V a, V b) { return _mm_cmpge_ps(a, b); }
  static V gt(V a, V b) { return _mm_cmpgt_ps(a, b); }
  static V eq(V a, V b) { return _mm_cmpeq_ps(a, b); }
  static V neq(V a, V b) { return _mm_cmpneq_ps(a, b); }
  static bool any(V mask) { return _mm_movemask_ps(mask) != 0; }
  static I truncate(V a) { return _mm_cvttps_epi32(a); }
  static V to_float(I a) { return _mm_cvtepi32_ps(a); }
  static I add_int(I a, int b) { return _mm_add_epi32(a, _mm_set1_epi32(b)); }
  static V exponent_bits(I a) { return _mm_castsi128_ps(_mm_slli_epi32(a, 23)); }
  static float sum(V a) {
    alignas(16) float v[4];
    _mm_storeu_ps(v, a);
    return (v[0] + v[1]) + (v[2] + v[3]);
  }
};

template <class L>
inline typename L::V select(typename L::V mask, typename L::V a, typename L::V b) {
  return L::bit_or(L::bit_and(mask, a), L::and_not(mask, b));
}

// exp for x <= 88 (Cephes' single-precision polynomial: about 1 ulp over the range used).
template <class L>
inline typename L::V exp_lanes(typename L::V x) {
  using V = typename L::V;
  x = L::max(x, L::set1(-87.0f));
  const V fx = L::add(L::mul(x, L::set1(1.44269504088896341f)), L::set1(0.5f));
  V nf = L::to_float(L::truncate(fx));
  nf = L::sub(nf, L::bit_and(L::gt(nf, fx), L::set1(1.0f)));  // floor for negative values
  const auto n = L::truncate(nf);
  x = L::sub(x, L::mul(nf, L::set1(0.693359375f)));
  x = L::sub(x, L::mul(nf, L::set1(-2.12194440e-4f)));
  V y = L::set1(1.9875691500e-4f);
  y = L::add(L::mul(y, x), L::set1(1.3981999507e-3f));
  y = L::add(L::mul(y, x), L::set1(8.3334519073e-3f));
  y = L::add(L::mul(y, x), L::set1(4.1665795894e-2f));
  y = L::add(L::mul(y, x), L::set1(1.6666665459e-1f));
  y = L::add(L::mul(y, x), L::set1(5.0000001201e-1f));
  y = L::add(L::mul(L::mul(y, x), x), L::add(x, L::set1(1.0f)));
  return L::mul(y, L::exponent_bits(L::add_int(n, 127)));
}

// The nearest point of the triangle's boundary to each lane's pixel centre: its signed squared
// distance d (negative inside), its edge, its position t along that edge, pixel minus it.
template <class L>
struct NearestLanes {
  typename L::V d, t, dx, dy, edge;
};

template <class L>
inline NearestLanes<L> signed_distance_lanes(const Face2<float>& f, typename L::V px, float py) {
  using V = typename L::V;
  NearestLanes<L> n;
  n.d = L::set1(std::numeric_limits<float>::max());
  n.t = n.dx = n.dy = n.edge = L::zero();
  V inside = f.area2 != 0 ? L::all_ones() : L::zero();
  const V zero = L::zero(), one = L::set1(1.0f);
  for (int k = 0; k < 3; ++k) {
    const V ax = L::sub(px, L::set1(f.x[k]));
    const V ay = L::set1(py - f.y[k]);
    const V ex = L::set1(f.ex[k]), ey = L::set1(f.ey[k]);
    V t = L::mul(L::add(L::mul(ax, ex), L::mul(ay, ey)), L::set1(f.inv_len2[k]));
    t = L::min(L::max(t, zero), one);
    const V dx = L::sub(ax, L::mul(t, ex));
    const V dy = L::sub(ay, L::mul(t, ey));
    const V d2 = L::add(L::mul(dx, dx), L::mul(dy, dy));
    const V closer = L::lt(d2, n.d);
    n.d = select<L>(closer, d2, n.d);
    n.t = select<L>(closer, t, n.t);
    n.dx = select<L>(closer, dx, n.dx);
    n.dy = select<L>(closer, dy, n.dy);
    n.edge = select<L>(closer, L::set1(static_cast<float>(k)), n.edge);
    const V cross = L::sub(L::mul(ex, ay), L::mul(ey, ax));
    inside = L::bit_and(inside, f.area2 > 0 ? L::ge(cross, zero) : L::le(cross, zero));
  }
  n.d = select<L>(inside, L::sub(zero, n.d), n.d);
  return n;
}

// Calls window(start, index, mine) for windows of L::kWidth pixels covering [x0, x1] of a row
// `width` pixels wide (width >= L::kWidth): index holds the lanes' pixel columns, mine masks
// the lanes of [x0, x1] that no earlier window of the span had.
template <class L, typename Window>
inline void for_each_window(int x0, int x1, int width, const Window& window) {
  using V = typename L::V;
  const V lane = L::iota();
  for (int x = x0; x <= x1;) {
    const int start = x + L::kWidth - 1 <= x1 ? x : std::max(0, std::min(x1, width - 1) - L::kWidth + 1);
    const V index = L::add(L::set1(static_cast<float>(start)), lane);
    const V mine = L::bit_and(L::ge(index, L::set1(static_cast<float>(x))), L::le(index, L::set1(static_cast<float>(x1))));
    window(start, index, mine);
    x = start + L::kWidth;
  }
}

// Forward over one span of a row: keep[x] *= 1 - p = sigmoid(d / sigma) = u / (1 + u),
// u = exp(d / sigma) <= 1/eps - 1.
template <class L>
inline void forward_span_lanes(float* row, const Face2<float>& f, int y, int x0, int x1, int width, float band2,
                               float inv_sigma) {
  using V = typename L::V;
  const float py = y + 0.5f;
  const V saturated = L::set1(kSaturated<float>), band = L::set1(band2), scale = L::set1(inv_sigma);
  const V one = L::set1(1.0f), half = L::set1(0.5f);
  for_each_window<L>(x0, x1, width, [&](int start, V index, V mine) {
    const V keep = L::load(row + start);
    const V live = L::bit_and(mine, L::ge(keep, saturated));
    if (!L::any(live)) return;
    const NearestLanes<L> n = signed_distance_lanes<L>(f, L::add(index, half), py);
    const V use = L::bit_and(live, L::le(n.d, band));
    if (!L::any(use)) return;
    const V u = exp_lanes<L>(L::mul(L::min(n.d, band), scale));
    const V factor = L::div(u, L::add(one, u));
    L::store(row + start, select<L>(use, L::mul(keep, factor), keep));
  });
}

// A face's gradient over the spans of one band: per edge, lane sums of the four components
// (vertex a x, y; vertex b x, y), reduced and added to the vertices once per face.
template <class L>
struct EdgeSums {
  typename L::V sum[3][4];
};

// Backward over one span, adding to the face's sums: grad_row / keep_row point at the row's
// first pixel. Per pair d alpha / d d = -keep p / sigma (1 - p cancels analytically, so a
// saturating face needs no division by a vanishing number), and d = +-|q - c|^2 with
// c = a + t (b - a): d d / d a = -+2 (q - c)(1 - t), d d / d b = -+2 (q - c) t.
template <class L>
inline void backward_span_lanes(const float* grad_row, const float* keep_row, EdgeSums<L>& sums, const Face2<float>& f,
                                int y, int x0, int x1, int width, float band2, float inv_sigma) {
  using V = typename L::V;
  const float py = y + 0.5f;
  const V saturated = L::set1(kSaturated<float>), band = L::set1(band2), scale_sigma = L::set1(inv_sigma);
  const V zero = L::zero(), one = L::set1(1.0f), two = L::set1(2.0f), half = L::set1(0.5f);
  for_each_window<L>(x0, x1, width, [&](int start, V index, V mine) {
    const V up = L::load(grad_row + start), kp = L::load(keep_row + start);
    const V live = L::bit_and(mine, L::bit_and(L::neq(up, zero), L::ge(kp, saturated)));
    if (!L::any(live)) return;
    const NearestLanes<L> n = signed_distance_lanes<L>(f, L::add(index, half), py);
    const V use = L::bit_and(live, L::le(n.d, band));
    if (!L::any(use)) return;
    const V u = exp_lanes<L>(L::mul(L::min(n.d, band), scale_sigma));
    const V p = L::div(one, L::add(one, u));
    // scale = -2 sign(d) grad_d with grad_d = -up keep p / sigma: = 2 sign(d) up keep p / sigma.
    const V magnitude = L::mul(L::mul(L::mul(two, up), L::mul(kp, p)), scale_sigma);
    const V signed_magnitude = select<L>(L::lt(n.d, zero), L::sub(zero, magnitude), magnitude);
    const V scale = L::bit_and(use, signed_magnitude);
    const V sx = L::mul(scale, n.dx), sy = L::mul(scale, n.dy);
    const V a_x = L::mul(sx, L::sub(one, n.t)), a_y = L::mul(sy, L::sub(one, n.t));
    const V b_x = L::mul(sx, n.t), b_y = L::mul(sy, n.t);
    for (int e = 0; e < 3; ++e) {
      const V on = L::eq(n.edge, L::set1(static_cast<float>(e)));  // scale is 0 outside `use`
      V* s = sums.sum[e];
      s[0] = L::add(s[0], L::bit_and(on, a_x));
      s[1] = L::add(s[1], L::bit_and(on, a_y));
      s[2] = L::add(s[2], L::bit_and(on, b_x));
      s[3] = L::add(s[3], L::bit_and(on, b_y));
    }
  });
}

// A band of rows: the forward pass multiplies keep_image (H,W) by every pair's 1 - p; the
// backward adds every pair's gradient to grad_vertices (V,2) of this image.
template <class L>
inline void forward_band_lanes(const BandOfRows<float>& b, float* keep_image) {
  for_each_span_in_band(b, [&](int y, const Face2<float>& f, int x0, int x1) {
    forward_span_lanes<L>(keep_image + static_cast<int64_t>(y) * b.width, f, y, x0, x1, b.width, b.band2, b.inv_sigma);
  });
}

template <class L>
inline void backward_band_lanes(const BandOfRows<float>& b, const float* grad_image_alpha, const float* keep_image,
                                float* grad_vertices) {
  for (int64_t i = 0; i < b.count; ++i) {
    const Face2<float>& f = b.faces[b.items[i]];
    EdgeSums<L> sums;
    for (auto& edge : sums.sum) {
      for (auto& component : edge) component = L::zero();
    }
    bool visited = false;
    for_each_row_span(f, b, [&](int y, int x0, int x1) {
      const int64_t row = static_cast<int64_t>(y) * b.width;
      backward_span_lanes<L>(grad_image_alpha + row, keep_image + row, sums, f, y, x0, x1, b.width, b.band2, b.inv_sigma);
      visited = true;
    });
    if (!visited) continue;  // its sums are zeros
    for (int e = 0; e < 3; ++e) {
      const auto* s = sums.sum[e];
      add_edge(grad_vertices, f, e, L::sum(s[0]), L::sum(s[1]), L::sum(s[2]), L::sum(s[3]));
    }
  }
}
#endif  // __SSE2__

}  // namespace

// The AVX2 translation unit's entry points (soft_silhouette_cpu_avx2.cpp), the lane code above
// with 8 lanes; call only where cpu_has_avx2() (which is false in a build without them).
bool cpu_has_avx2();
void forward_band_avx2(const BandOfRows<float>& band, float* keep_image);
void backward_band_avx2(const BandOfRows<float>& band, const float* grad_image_alpha, const float* keep_image, float* grad_vertices);

}  // namespace atu::render::kernels
