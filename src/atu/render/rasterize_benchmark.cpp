// Frames per second of the rasterizer and the shaded conditioning render for a ~14k-face
// human (../shared/data/meshes/human_man.obj, 13,776 faces; a 14k-face sphere when absent)
// filling most of the image height. Run: build/release/bench/rasterize_benchmark
#include <benchmark/benchmark.h>
#include <fmt/format.h>

#include "atu/core/parallel.h"
#include "atu/core/testing.h"
#include "atu/geometry/clean_mesh.h"
#include "atu/geometry/normalize.h"
#include "atu/geometry/primitives.h"
#include "atu/io/mesh_import.h"
#include "atu/render/rasterize.h"
#include "atu/render/shade.h"

namespace atu::render {
namespace {

struct Scene {
  geometry::TriangleMesh mesh;
  std::string source;
};

const Scene& scene() {
  static const Scene s = [] {
    Scene s;
    const auto path = testing::shared_data_dir() / "meshes" / "human_man.obj";
    if (std::filesystem::exists(path)) {
      const io::RawMesh raw = io::import_mesh(path);
      s.mesh = geometry::clean_mesh({raw.vertices, raw.faces});
      s.source = "human_man.obj";
    } else {
      s.mesh = geometry::make_uv_sphere({0, 0, 0}, 0.5f, 84, 84);
      s.source = "sphere";
    }
    const geometry::Normalization n = geometry::compute_normalization(s.mesh, geometry::UpAxis::kPosY);
    s.mesh.vertices = n.apply(s.mesh.vertices);
    return s;
  }();
  return s;
}

Camera bench_camera(int width, int height) {
  const Eigen::AlignedBox3f box = geometry::bounding_box(scene().mesh.vertices);
  return orbit_camera(0, 0, framing_distance(box, 0, 0, 35, width, height), 35, width, height);
}

void set_labels(benchmark::State& state, int width, int height, const std::string& extra = "") {
  state.counters["fps"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.SetLabel(fmt::format("{} ({} faces) {}x{} threads={}", scene().source, scene().mesh.num_faces(), width, height,
                             num_threads()) + extra);
}

void BM_Rasterize(benchmark::State& state) {
  const int width = static_cast<int>(state.range(0)), height = static_cast<int>(state.range(1));
  set_num_threads(static_cast<int>(state.range(2)));
  const Camera cam = bench_camera(width, height);
  for (auto _ : state) {
    RasterBuffers buffers = rasterize(scene().mesh.vertices, scene().mesh.faces, cam);
    benchmark::DoNotOptimize(buffers.face_id.data());
  }
  set_labels(state, width, height);
}

void BM_RenderShaded(benchmark::State& state) {
  const int width = static_cast<int>(state.range(0)), height = static_cast<int>(state.range(1));
  set_num_threads(static_cast<int>(state.range(2)));
  ShadeOptions options;
  options.supersample = static_cast<int>(state.range(3));
  const Camera cam = bench_camera(width, height);
  for (auto _ : state) {
    Image image = render_shaded(scene().mesh.vertices, scene().mesh.faces, cam, options);
    benchmark::DoNotOptimize(image.pixels.data());
  }
  set_labels(state, width, height, fmt::format(" supersample={}", options.supersample));
}

BENCHMARK(BM_Rasterize)
    ->ArgNames({"W", "H", "threads"})
    ->Args({384, 640, 1})
    ->Args({384, 640, 2})
    ->Args({768, 1280, 1})
    ->Args({768, 1280, 2})
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RenderShaded)
    ->ArgNames({"W", "H", "threads", "ss"})
    ->Args({384, 640, 1, 1})
    ->Args({384, 640, 1, 3})
    ->Args({768, 1280, 1, 3})
    ->Args({768, 1280, 2, 3})
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace atu::render

BENCHMARK_MAIN();
