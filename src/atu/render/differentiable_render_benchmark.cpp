// The paper's working setting for the differentiable renderers: 384x640, batch 8, a ~14k-face
// body (../shared/data/meshes/human_man.obj, 13,776 faces; the default body when absent)
// filling about half the image height, forward + backward.
// Run: build/release/bench/differentiable_render_benchmark
#include <ATen/Parallel.h>
#include <benchmark/benchmark.h>
#include <fmt/format.h>

#include "atu/body/default_body.h"
#include "atu/core/parallel.h"
#include "atu/core/runtime.h"
#include "atu/core/testing.h"
#include "atu/geometry/clean_mesh.h"
#include "atu/geometry/normalize.h"
#include "atu/io/mesh_import.h"
#include "atu/render/interpolate.h"
#include "atu/render/project.h"
#include "atu/render/soft_silhouette.h"
#include "atu/render/vertex_normals.h"

namespace atu::render {
namespace {

constexpr int kWidth = 384, kHeight = 640, kBatch = 8;

struct Scene {
  torch::Tensor vertices;  // (8,V,3)
  torch::Tensor faces;
  std::vector<Camera> cameras;
  std::string name;
};

const Scene& scene() {
  static const Scene s = [] {
    Scene s;
    geometry::TriangleMesh mesh;
    const auto path = atu::testing::shared_data_dir() / "meshes" / "human_man.obj";
    if (std::filesystem::exists(path)) {
      const io::RawMesh raw = io::import_mesh(path);
      mesh = geometry::clean_mesh({raw.vertices, raw.faces});
      s.name = "human_man.obj";
    } else {
      const body::BodyModelData d = body::default_body();
      mesh = {d.template_vertices, d.faces};
      s.name = "default body";
    }
    const geometry::Normalization n = geometry::compute_normalization(mesh, geometry::UpAxis::kPosY);
    mesh.vertices = n.apply(mesh.vertices);  // height 1, centred
    const torch::Tensor v = torch::from_blob(mesh.vertices.data(), {mesh.num_vertices(), 3}).clone();
    std::vector<torch::Tensor> frames;
    for (int b = 0; b < kBatch; ++b) frames.push_back(v + 0.01f * b);
    s.vertices = torch::stack(frames, 0);
    s.faces = torch::from_blob(mesh.faces.data(), {mesh.num_faces(), 3}, torch::kInt32).to(torch::kInt64);
    // Height 1 spans half the image: distance = f / (320 px).
    const float fov = 40.0f;
    const float focal = 0.5f * kHeight / std::tan(0.5f * fov * static_cast<float>(M_PI) / 180.0f);
    for (int b = 0; b < kBatch; ++b) s.cameras.push_back(orbit_camera(10.0f * b, 0, focal / 320.0f, fov, kWidth, kHeight));
    s.name += fmt::format(" ({} faces)", mesh.num_faces());
    return s;
  }();
  return s;
}

// Both pools to n threads: libtorch's, and atu's, on which the interpolation's rasters run.
void use_threads(int n) {
  at::set_num_threads(n);
  set_num_threads(n);
}

void BM_SoftSilhouette(benchmark::State& state) {
  configure_runtime();
  use_threads(static_cast<int>(state.range(0)));
  SoftSilhouetteOptions options;
  options.sigma = static_cast<double>(state.range(1)) / 10.0;
  for (auto _ : state) {
    torch::Tensor v = scene().vertices.clone().requires_grad_(true);
    const torch::Tensor alpha = soft_silhouette(v, scene().faces, scene().cameras, kHeight, kWidth, options);
    alpha.sum().backward();
    benchmark::DoNotOptimize(v.grad().data_ptr<float>());
  }
  state.SetLabel(fmt::format("{} batch {} {}x{} sigma={:.1f}px^2 threads={}", scene().name, kBatch, kWidth, kHeight,
                             options.sigma, state.range(0)));
}

void BM_Interpolate64(benchmark::State& state) {
  configure_runtime();
  use_threads(static_cast<int>(state.range(0)));
  const int64_t height = kHeight / state.range(1), width = kWidth / state.range(1);
  std::vector<Camera> cameras;
  for (const Camera& c : scene().cameras) cameras.push_back(c.resized(static_cast<int>(width), static_cast<int>(height)));
  const torch::Tensor attributes = torch::randn({1, scene().vertices.size(1), 64});
  // A loss like the dense-feature term: a per-pixel product with the frame's features.
  const torch::Tensor target = torch::randn({kBatch, height, width, 64});
  for (auto _ : state) {
    torch::Tensor v = scene().vertices.clone().requires_grad_(true);
    torch::Tensor a = attributes.clone().requires_grad_(true);
    const Interpolated out = interpolate(v, scene().faces, cameras, static_cast<int>(height), static_cast<int>(width), a);
    (out.image * target).sum().backward();
    benchmark::DoNotOptimize(a.grad().data_ptr<float>());
  }
  state.SetLabel(fmt::format("{} batch {} {}x{} C=64 threads={}", scene().name, kBatch, width, height, state.range(0)));
}

// The shading term's smooth normals: vertex_normals forward and backward (a weighted sum of the
// normals as the loss), for the batch of 8.
void BM_VertexNormals(benchmark::State& state) {
  configure_runtime();
  use_threads(static_cast<int>(state.range(0)));
  const torch::Tensor weights = torch::randn(scene().vertices.sizes());
  for (auto _ : state) {
    torch::Tensor v = scene().vertices.clone().requires_grad_(true);
    (vertex_normals(v, scene().faces) * weights).sum().backward();
    benchmark::DoNotOptimize(v.grad().data_ptr<float>());
  }
  state.SetLabel(fmt::format("{} batch {} threads={}", scene().name, kBatch, state.range(0)));
}
BENCHMARK(BM_VertexNormals)->ArgName("threads")->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

// The CPU kernel alone, one thread, by instruction set (0 scalar, 1 SSE2, 2 AVX2), pass
// (0 forward, 1 backward) and pixels (0 all; 1 where the hard silhouette and itself moved
// 2 px sideways differ, as the tracker's debiased term asks for), at sigma = 3.7 px^2.
void BM_SoftSilhouetteKernel(benchmark::State& state) {
  configure_runtime();
  use_threads(1);
  const auto simd = static_cast<kernels::Simd>(state.range(0));
  if (simd == kernels::Simd::kAvx2 && kernels::widest_simd() != kernels::Simd::kAvx2) {
    state.SkipWithError("this CPU has no AVX2");
    return;
  }
  const SoftSilhouetteOptions options;
  const Projected p = project_vertices(scene().vertices, scene().cameras);
  const torch::Tensor valid = p.depth > options.near;
  torch::Tensor needed;
  if (state.range(2) == 1) {
    const torch::Tensor hard =
        kernels::soft_silhouette_forward_cpu(p.pixels, valid, scene().faces, kHeight, kWidth, options.sigma, options.epsilon)[0] > 0.5;
    needed = hard.logical_xor(hard.roll(2, 2));
  }
  const auto forward = kernels::soft_silhouette_forward_cpu(p.pixels, valid, scene().faces, kHeight, kWidth, options.sigma,
                                                            options.epsilon, needed, simd);
  const torch::Tensor grad_alpha = needed.defined() ? needed.to(torch::kFloat32) : torch::ones_like(forward[0]);
  for (auto _ : state) {
    if (state.range(1) == 0) {
      const auto out = kernels::soft_silhouette_forward_cpu(p.pixels, valid, scene().faces, kHeight, kWidth, options.sigma,
                                                            options.epsilon, needed, simd);
      benchmark::DoNotOptimize(out[0].data_ptr<float>());
    } else {
      const torch::Tensor g = kernels::soft_silhouette_backward_cpu(grad_alpha, forward[1], p.pixels, valid, scene().faces,
                                                                    options.sigma, options.epsilon, simd);
      benchmark::DoNotOptimize(g.data_ptr<float>());
    }
  }
  static const char* const kSimd[] = {"scalar", "SSE2", "AVX2"};
  const double share = needed.defined() ? needed.to(torch::kFloat32).mean().item<double>() : 1.0;
  state.SetLabel(fmt::format("{} batch {} {}x{} {} {} pixels {:.1f}%", scene().name, kBatch, kWidth, kHeight, kSimd[state.range(0)],
                             state.range(1) == 0 ? "forward" : "backward", 100 * share));
}
BENCHMARK(BM_SoftSilhouetteKernel)
    ->ArgNames({"simd", "backward", "needed"})
    ->ArgsProduct({{0, 1, 2}, {0, 1}, {0, 1}})
    ->Unit(benchmark::kMillisecond);

// Second argument: sigma in tenths of a squared pixel.
BENCHMARK(BM_SoftSilhouette)
    ->ArgNames({"threads", "sigma10"})
    ->Args({1, 37})
    ->Args({2, 37})
    ->Args({2, 2})
    ->Args({2, 5})
    ->Args({2, 10})
    ->Args({2, 20})
    ->Args({2, 80})
    ->Unit(benchmark::kMillisecond);
// Second argument: image size divisor (1: 384x640, 4: 96x160, about a DINOv2 patch grid).
BENCHMARK(BM_Interpolate64)->ArgNames({"threads", "divisor"})->Args({1, 1})->Args({2, 1})->Args({2, 4})->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace atu::render

BENCHMARK_MAIN();
