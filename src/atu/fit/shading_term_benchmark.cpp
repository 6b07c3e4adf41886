// The tracker's shading term at its working setting: the Lambert render of a batch of 8 frames
// at the silhouettes' size (half of 384x640), the term, and the backward pass to the vertices,
// one thread, with and without the occlusion edges (which need the render's depth). The body is
// the default body turned 0 to 70 degrees across the batch, so that in the turned frames an arm
// lies in front of the torso and the render has occlusion edges to find.
// Run: build/release/bench/shading_term_benchmark
#include <ATen/Parallel.h>
#include <cmath>
#include <vector>
#include <benchmark/benchmark.h>
#include <fmt/format.h>

#include "atu/body/default_body.h"
#include "atu/core/parallel.h"
#include "atu/core/runtime.h"
#include "atu/fit/shading_term.h"
#include "atu/geometry/normalize.h"

namespace atu::fit {
namespace {

constexpr int kWidth = 192, kHeight = 320, kBatch = 8;

struct Scene {
  torch::Tensor vertices;  // (8,V,3) the frames' meshes
  torch::Tensor observed;  // (8,V,3) the "video's": the same, moved a little
  torch::Tensor faces;     // (F,3) int64
  render::Camera camera;
  std::string name;
};

const Scene& scene() {
  static const Scene s = [] {
    Scene s;
    const body::BodyModelData d = body::default_body();
    geometry::TriangleMesh mesh{d.template_vertices, d.faces};
    const geometry::Normalization n = geometry::compute_normalization(mesh, geometry::UpAxis::kPosY);
    mesh.vertices = n.apply(mesh.vertices);  // height 1, centred: the tracker's body-height units
    const torch::Tensor v = torch::from_blob(mesh.vertices.data(), {mesh.num_vertices(), 3}).clone();
    // Frame b: the body turned by 10 b degrees about its vertical axis.
    std::vector<torch::Tensor> frames;
    for (int b = 0; b < kBatch; ++b) {
      const float a = 10.0f * b * static_cast<float>(M_PI) / 180.0f;
      const torch::Tensor turn =
          torch::tensor({std::cos(a), 0.0f, std::sin(a), 0.0f, 1.0f, 0.0f, -std::sin(a), 0.0f, std::cos(a)}).view({3, 3});
      frames.push_back(torch::matmul(v, turn.t()));
    }
    s.vertices = torch::stack(frames, 0);
    s.observed = s.vertices + 0.01f * torch::sin(17.0f * s.vertices);
    s.faces = torch::from_blob(mesh.faces.data(), {mesh.num_faces(), 3}, torch::kInt32).to(torch::kInt64);
    // The body's height fills 0.8 of the image's, near the default camera's framing.
    const float fov = 40.0f;
    const float distance = 0.5f * kHeight / std::tan(0.5f * fov * static_cast<float>(M_PI) / 180.0f) / (0.8f * kHeight);
    s.camera = render::orbit_camera(0, 0, distance, fov, kWidth, kHeight);
    s.name = fmt::format("default body ({} faces)", mesh.num_faces());
    return s;
  }();
  return s;
}

// Argument: the occlusion margin in pixels at this height (0: the edges not looked for).
void BM_ShadingTerm(benchmark::State& state) {
  configure_runtime();
  at::set_num_threads(1);
  set_num_threads(1);  // atu's own pool too: the rasters run one image per thread
  ShadingTermOptions options;
  options.occlusion_margin = static_cast<double>(state.range(0)) / kHeight;
  const LambertRender video = render_lambert(scene().observed, scene().faces, scene().camera, kHeight, kWidth, options);
  const torch::Tensor silhouette = video.mask.to(torch::kFloat32);
  for (auto _ : state) {
    torch::Tensor v = scene().vertices.clone().requires_grad_(true);
    const LambertRender r = render_lambert(v, scene().faces, scene().camera, kHeight, kWidth, options);
    shading_loss(r, video.intensity, silhouette, options).backward();
    benchmark::DoNotOptimize(v.grad().data_ptr<float>());
  }
  state.SetLabel(fmt::format("{} batch {} {}x{} occlusion margin {} px, 1 thread", scene().name, kBatch, kWidth, kHeight,
                             state.range(0)));
}
BENCHMARK(BM_ShadingTerm)->ArgName("margin_px")->Arg(0)->Arg(2)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace atu::fit

BENCHMARK_MAIN();
