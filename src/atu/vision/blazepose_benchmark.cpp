// Milliseconds per image for the BlazePose detector and each landmark model, 1 and 2 threads.
// Run: build/release/bench/blazepose_benchmark
#include <ATen/Parallel.h>
#include <benchmark/benchmark.h>

#include "atu/core/runtime.h"
#include "atu/vision/model_files.h"
#include "atu/vision/tflite_interpreter.h"

namespace atu::vision {
namespace {

void run(benchmark::State& state, const std::string& file) {
  configure_runtime();
  at::set_num_threads(static_cast<int>(state.range(0)));
  const auto path = models_dir() / file;
  if (!std::filesystem::exists(path)) {
    state.SkipWithError("BlazePose models not installed (./setup.sh)");
    return;
  }
  const TfLiteInterpreter interpreter(load_tflite(path));
  const std::vector<int> shape = interpreter.input_shape();
  const torch::Tensor input = torch::rand({shape[0], shape[1], shape[2], shape[3]});
  for (auto _ : state) benchmark::DoNotOptimize(interpreter.run({input}));
  state.SetLabel(file + " threads=" + std::to_string(state.range(0)));
}

void BM_Detector(benchmark::State& s) { run(s, "pose_detection.tflite"); }
void BM_LandmarkLite(benchmark::State& s) { run(s, "pose_landmark_lite.tflite"); }
void BM_LandmarkFull(benchmark::State& s) { run(s, "pose_landmark_full.tflite"); }
void BM_LandmarkHeavy(benchmark::State& s) { run(s, "pose_landmark_heavy.tflite"); }

BENCHMARK(BM_Detector)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_LandmarkLite)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_LandmarkFull)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_LandmarkHeavy)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace atu::vision

BENCHMARK_MAIN();
