// CPU kernel of the soft silhouette (soft_silhouette.h): faces binned into bands of rows per
// image, each (image, band) a unit of work for at::parallel_for; inside a band every face
// visits the pixels of its bounding box grown by the blur band. float32 runs the lane code of
// soft_silhouette_spans.h, 8 lanes where the CPU has AVX2 (soft_silhouette_cpu_avx2.cpp) and
// 4 (SSE2) otherwise; float64, and a build for another CPU, the scalar loops here.
//
// Forward stores keep = prod_k (1 - p_k) per pixel. The backward needs, per pair,
// d alpha / d d_k = -keep * p_k / sigma: (1 - p_k) cancels analytically, so faces that
// saturate a pixel (p_k -> 1) need no division by a vanishing number.
//
// Both passes leave out the (face, band of rows) pairs that reach no pixel they must visit:
// the backward's are the pixels with a gradient that are not saturated (inside a body most
// pixels are), the forward's those the caller asks for (all, unless `needed` says). A tile map
// per image (8 x 8 pixels, a prefix count per band of rows) answers for a face's box in O(1),
// and per row the next and last such pixel leave out a face's rows with none and cut the
// forward's spans to them. What is left out would have added exactly nothing, so the results
// are the same to the bit.
#include <ATen/Parallel.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <type_traits>
#include <vector>

#include "atu/render/soft_silhouette.h"
#include "atu/render/soft_silhouette_spans.h"

namespace atu::render::kernels {
namespace {

constexpr int kBandRows = 8;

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

// The 8 x 8 tiles of each image that hold a pixel the pass must visit (no prefix: every tile),
// and per row where those pixels are (BandOfRows::next_live, last_live).
struct LiveTiles {
  static constexpr int kTile = 8;  // columns per tile; rows per tile = kBandRows
  int tiles_x = 0;
  std::vector<std::vector<int32_t>> prefix;  // per image: per band, tiles_x + 1 running counts
  std::vector<std::vector<int32_t>> next, last;  // per image (H,W)

  // Whether band `band_index` of image b has a live tile among the columns [x0, x1].
  bool any(int64_t b, int band_index, int x0, int x1) const {
    if (prefix.empty()) return true;
    const int32_t* row = prefix[static_cast<size_t>(b)].data() + static_cast<int64_t>(band_index) * (tiles_x + 1);
    return row[x1 / kTile + 1] > row[x0 / kTile];
  }
};

// live(b, y, x) -> bool for every pixel of the batch.
template <typename Live>
LiveTiles live_tiles(int64_t batch, int height, int width, const Live& live) {
  static_assert(LiveTiles::kTile == kBandRows, "tiles are square, a band of rows high");
  LiveTiles t;
  const int bands = (height + kBandRows - 1) / kBandRows;
  t.tiles_x = (width + LiveTiles::kTile - 1) / LiveTiles::kTile;
  t.prefix.resize(static_cast<size_t>(batch));
  t.next.resize(static_cast<size_t>(batch));
  t.last.resize(static_cast<size_t>(batch));
  at::parallel_for(0, batch, 1, [&](int64_t b0, int64_t b1) {
    std::vector<char> tile(static_cast<size_t>(t.tiles_x));
    for (int64_t b = b0; b < b1; ++b) {
      auto& prefix = t.prefix[static_cast<size_t>(b)];
      auto& next = t.next[static_cast<size_t>(b)];
      auto& last = t.last[static_cast<size_t>(b)];
      prefix.assign(static_cast<size_t>(bands) * (t.tiles_x + 1), 0);
      next.resize(static_cast<size_t>(height) * width);
      last.resize(static_cast<size_t>(height) * width);
      for (int band_index = 0; band_index < bands; ++band_index) {
        std::fill(tile.begin(), tile.end(), 0);
        for (int y = band_index * kBandRows; y < std::min(height, (band_index + 1) * kBandRows); ++y) {
          int32_t* next_row = next.data() + static_cast<int64_t>(y) * width;
          int32_t* last_row = last.data() + static_cast<int64_t>(y) * width;
          int32_t seen = -1;
          for (int x = 0; x < width; ++x) {
            if (live(b, y, x)) {
              tile[static_cast<size_t>(x / LiveTiles::kTile)] = 1;
              seen = x;
            }
            last_row[x] = seen;
          }
          seen = width;
          for (int x = width - 1; x >= 0; --x) {
            if (last_row[x] == x) seen = x;
            next_row[x] = seen;
          }
        }
        int32_t* row = prefix.data() + static_cast<int64_t>(band_index) * (t.tiles_x + 1);
        for (int i = 0; i < t.tiles_x; ++i) row[i + 1] = row[i] + tile[static_cast<size_t>(i)];
      }
    }
  });
  return t;
}

template <typename T>
struct Setup {
  std::vector<std::vector<Face2<T>>> faces;   // per image
  std::vector<std::vector<int64_t>> offsets;  // per image: band -> first index in items
  std::vector<std::vector<int32_t>> items;    // per image: face indices by band
  int bands = 0;
  T band = 0;  // the blur band's radius in pixels the faces were binned with
};

template <typename T>
Setup<T> setup(const torch::Tensor& pixels, const torch::Tensor& valid, const torch::Tensor& faces, int height, int width,
               T band, const LiveTiles& live) {
  const int64_t batch = pixels.size(0), nf = faces.size(0);
  const auto p = pixels.accessor<T, 3>();
  const auto ok = valid.accessor<bool, 2>();
  const auto fi = faces.accessor<int64_t, 2>();
  Setup<T> s;
  s.bands = (height + kBandRows - 1) / kBandRows;
  s.band = band;
  s.faces.resize(static_cast<size_t>(batch));
  s.offsets.resize(static_cast<size_t>(batch));
  s.items.resize(static_cast<size_t>(batch));
  at::parallel_for(0, batch, 1, [&](int64_t b0, int64_t b1) {
    for (int64_t b = b0; b < b1; ++b) {
      const auto reaches = [&](const Face2<T>& face, int band_index) { return live.any(b, band_index, face.x0, face.x1); };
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
        bool reaches_any = false;
        for (int band_index = face.y0 / kBandRows; band_index <= face.y1 / kBandRows && !reaches_any; ++band_index) {
          reaches_any = reaches(face, band_index);
        }
        if (!reaches_any) continue;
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
        for (int band_index = face.y0 / kBandRows; band_index <= face.y1 / kBandRows; ++band_index) {
          if (reaches(face, band_index)) offsets[band_index + 1]++;
        }
      }
      for (int i = 0; i < s.bands; ++i) offsets[i + 1] += offsets[i];
      auto& items = s.items[b];
      items.resize(static_cast<size_t>(offsets[s.bands]));
      std::vector<int64_t> cursor(offsets.begin(), offsets.end() - 1);
      for (size_t i = 0; i < list.size(); ++i) {
        for (int band_index = list[i].y0 / kBandRows; band_index <= list[i].y1 / kBandRows; ++band_index) {
          if (reaches(list[i], band_index)) items[cursor[band_index]++] = static_cast<int32_t>(i);
        }
      }
    }
  });
  return s;
}

// The scalar loops (float64, and float32 where no lane code applies): the same arithmetic as
// the lanes', with std::exp.
template <typename T>
void forward_span_scalar(T* row, const Face2<T>& f, int y, int x0, int x1, T band2, T inv_sigma) {
  const T py = y + T(0.5);
  for (int x = x0; x <= x1; ++x) {
    T* keep = row + x;
    if (*keep < kSaturated<T>) continue;
    const Nearest<T> n = signed_distance(f, x + T(0.5), py);
    if (n.d > band2) continue;
    const T u = std::exp(n.d * inv_sigma);
    *keep *= u / (1 + u);
  }
}

// Per pair d alpha / d d = -keep p / sigma, and d = +-|q - c|^2 with c = a + t (b - a):
// d d / d a = -+2 (q - c)(1 - t), d d / d b = -+2 (q - c) t (as backward_span_lanes).
template <typename T>
void backward_span_scalar(const T* grad_row, const T* keep_row, T* grad_image, const Face2<T>& f, int y, int x0, int x1,
                          T band2, T inv_sigma) {
  const T py = y + T(0.5);
  for (int x = x0; x <= x1; ++x) {
    const T grad = grad_row[x], keep = keep_row[x];
    if (grad == 0 || keep < kSaturated<T>) continue;
    const Nearest<T> n = signed_distance(f, x + T(0.5), py);
    if (n.d > band2) continue;
    const T u = std::exp(n.d * inv_sigma);
    const T grad_d = -grad * keep * (1 / (1 + u)) * inv_sigma;
    const T scale = -2 * (n.d < 0 ? T(-1) : T(1)) * grad_d;
    add_edge(grad_image, f, n.edge, scale * n.dx * (1 - n.t), scale * n.dy * (1 - n.t), scale * n.dx * n.t,
             scale * n.dy * n.t);
  }
}

template <typename T>
T band_squared(double sigma, double epsilon) {
  // p = sigmoid(-d / sigma) >= epsilon  <=>  d <= sigma * ln(1 / epsilon - 1).
  return static_cast<T>(sigma * std::log(1.0 / epsilon - 1.0));
}

// The lane code runs float32 images at least as wide as its lanes.
template <typename T>
Simd usable_simd(Simd wanted, int width) {
  if (!std::is_same_v<T, float>) return Simd::kScalar;
  if (wanted == Simd::kAvx2 && (!cpu_has_avx2() || width < 8)) wanted = Simd::kSse2;
#if defined(__SSE2__)
  if (wanted == Simd::kSse2 && width < 4) wanted = Simd::kScalar;
#else
  wanted = Simd::kScalar;
#endif
  return wanted;
}

// Calls work(b, unit) for every (image b, band of rows), in parallel: one thread per unit.
// narrow: whether the units may cut spans to the live pixels (BandOfRows).
template <typename T, typename Work>
void for_each_band(const Setup<T>& s, const LiveTiles& live, bool narrow, int64_t batch, int height, int width, T band2,
                   T inv_sigma, const Work& work) {
  at::parallel_for(0, batch * s.bands, 1, [&](int64_t w0, int64_t w1) {
    for (int64_t unit = w0; unit < w1; ++unit) {
      const int64_t b = unit / s.bands;
      const int band_index = static_cast<int>(unit % s.bands);
      const int64_t first = s.offsets[b][band_index];
      const int row0 = band_index * kBandRows, row1 = std::min(height, row0 + kBandRows);
      const bool rows = !live.next.empty();
      work(b, BandOfRows<T>{s.faces[b].data(), s.items[b].data() + first, s.offsets[b][band_index + 1] - first, row0, row1,
                            width, s.band, band2, inv_sigma, rows ? live.next[static_cast<size_t>(b)].data() : nullptr,
                            rows ? live.last[static_cast<size_t>(b)].data() : nullptr, narrow});
    }
  });
}

// A band through the lane code: false where it must take the scalar loops (float64 always).
template <typename T>
bool forward_band_simd(Simd, const BandOfRows<T>&, T*) {
  return false;
}
bool forward_band_simd(Simd use, const BandOfRows<float>& unit, float* keep_image) {
#if defined(ATU_HAVE_AVX2_KERNELS)
  if (use == Simd::kAvx2) return forward_band_avx2(unit, keep_image), true;
#endif
#if defined(__SSE2__)
  if (use == Simd::kSse2) return forward_band_lanes<Sse2Lanes>(unit, keep_image), true;
#endif
  return false;
}

template <typename T>
bool backward_band_simd(Simd, const BandOfRows<T>&, const T*, const T*, T*) {
  return false;
}
bool backward_band_simd(Simd use, const BandOfRows<float>& unit, const float* grad_alpha_image, const float* keep_image,
                        float* grad_image) {
#if defined(ATU_HAVE_AVX2_KERNELS)
  if (use == Simd::kAvx2) return backward_band_avx2(unit, grad_alpha_image, keep_image, grad_image), true;
#endif
#if defined(__SSE2__)
  if (use == Simd::kSse2) return backward_band_lanes<Sse2Lanes>(unit, grad_alpha_image, keep_image, grad_image), true;
#endif
  return false;
}

}  // namespace

bool cpu_has_avx2() {
#if defined(ATU_HAVE_AVX2_KERNELS)
  static const bool has = __builtin_cpu_supports("avx2");
  return has;
#else
  return false;
#endif
}

Simd widest_simd() {
  if (cpu_has_avx2()) return Simd::kAvx2;
#if defined(__SSE2__)
  return Simd::kSse2;
#else
  return Simd::kScalar;
#endif
}

std::vector<torch::Tensor> soft_silhouette_forward_cpu(const torch::Tensor& pixels, const torch::Tensor& valid,
                                                       const torch::Tensor& faces, int height, int width, double sigma,
                                                       double epsilon, const torch::Tensor& needed, Simd simd) {
  const int64_t batch = pixels.size(0);
  // A pixel left out starts saturated (keep 0): the span loops pass over it, the backward too.
  torch::Tensor keep = needed.defined() ? needed.to(pixels.scalar_type()) : torch::ones({batch, height, width}, pixels.options());
  const int64_t image = static_cast<int64_t>(height) * width;
  LiveTiles live;
  if (needed.defined()) {
    const bool* wanted = needed.data_ptr<bool>();
    live = live_tiles(batch, height, width,
                      [&](int64_t b, int y, int x) { return wanted[b * image + static_cast<int64_t>(y) * width + x]; });
  }
  AT_DISPATCH_FLOATING_TYPES(pixels.scalar_type(), "soft_silhouette_forward_cpu", [&] {
    using T = scalar_t;
    const T band2 = band_squared<T>(sigma, epsilon);
    const Setup<T> s = setup<T>(pixels, valid, faces, height, width, std::sqrt(std::max(band2, T(0))), live);
    T* k = keep.data_ptr<T>();
    const T inv_sigma = static_cast<T>(1.0 / sigma);
    const Simd use = usable_simd<T>(simd, width);
    for_each_band<T>(s, live, true, batch, height, width, band2, inv_sigma, [&](int64_t b, const BandOfRows<T>& unit) {
      T* keep_image = k + b * image;
      if (forward_band_simd(use, unit, keep_image)) return;
      for_each_span_in_band(unit, [&](int y, const Face2<T>& f, int x0, int x1) {
        forward_span_scalar(keep_image + static_cast<int64_t>(y) * width, f, y, x0, x1, band2, inv_sigma);
      });
    });
  });
  torch::Tensor alpha = 1 - keep;
  if (needed.defined()) alpha.masked_fill_(needed.logical_not(), 0);
  return {alpha, keep};
}

torch::Tensor soft_silhouette_backward_cpu(const torch::Tensor& grad_alpha, const torch::Tensor& keep, const torch::Tensor& pixels,
                                           const torch::Tensor& valid, const torch::Tensor& faces, double sigma,
                                           double epsilon, Simd simd) {
  const int64_t batch = pixels.size(0), nv = pixels.size(1);
  const int height = static_cast<int>(keep.size(1)), width = static_cast<int>(keep.size(2));
  torch::Tensor grad = torch::zeros_like(pixels);
  AT_DISPATCH_FLOATING_TYPES(pixels.scalar_type(), "soft_silhouette_backward_cpu", [&] {
    using T = scalar_t;
    const T band2 = band_squared<T>(sigma, epsilon);
    const T* g = grad_alpha.data_ptr<T>();
    const T* k = keep.data_ptr<T>();
    const int64_t image = static_cast<int64_t>(height) * width;
    // The span loops' own test: a pixel with no gradient, or saturated, adds nothing.
    const LiveTiles live = live_tiles(batch, height, width, [&](int64_t b, int y, int x) {
      const int64_t i = b * image + static_cast<int64_t>(y) * width + x;
      return g[i] != 0 && k[i] >= kSaturated<T>;
    });
    const Setup<T> s = setup<T>(pixels, valid, faces, height, width, std::sqrt(std::max(band2, T(0))), live);
    const T inv_sigma = static_cast<T>(1.0 / sigma);
    const Simd use = usable_simd<T>(simd, width);
    // One gradient buffer per thread: faces of different bands share vertices.
    std::vector<std::vector<T>> partial(static_cast<size_t>(at::get_num_threads()));
    for_each_band<T>(s, live, false, batch, height, width, band2, inv_sigma, [&](int64_t b, const BandOfRows<T>& unit) {
      auto& buffer = partial[static_cast<size_t>(at::get_thread_num())];
      if (buffer.empty()) buffer.assign(static_cast<size_t>(batch * nv * 2), T(0));
      T* grad_image = buffer.data() + b * nv * 2;
      const T* grad_alpha_image = g + b * image;
      const T* keep_image = k + b * image;
      if (backward_band_simd(use, unit, grad_alpha_image, keep_image, grad_image)) return;
      for_each_span_in_band(unit, [&](int y, const Face2<T>& f, int x0, int x1) {
        const int64_t row = static_cast<int64_t>(y) * width;
        backward_span_scalar(grad_alpha_image + row, keep_image + row, grad_image, f, y, x0, x1, band2, inv_sigma);
      });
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
