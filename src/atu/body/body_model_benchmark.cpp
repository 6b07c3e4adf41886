// Forward + backward of each body model for a batch of 8 (the tracker's batch).
// Run: build/release/bench/body_model_benchmark
#include <benchmark/benchmark.h>

#include <ATen/Parallel.h>

#include "atu/body/body_model.h"
#include "atu/body/default_body.h"
#include "atu/body/makehuman.h"
#include "atu/core/runtime.h"
#include "atu/core/testing.h"

namespace atu::body {
namespace {

void run(benchmark::State& state, const BodyModelData& data) {
  configure_runtime();
  at::set_num_threads(static_cast<int>(state.range(0)));
  const BodyModel model(data);
  torch::manual_seed(0);
  const int64_t b = 8;
  for (auto _ : state) {
    torch::Tensor betas = torch::randn({b, model.num_shapes()}).requires_grad_(true);
    torch::Tensor pose = (torch::randn({b, model.num_joints(), 3}) * 0.3).requires_grad_(true);
    const BodyOutput out = model.forward(betas, pose);
    (out.vertices.square().sum() + out.joints.sum()).backward();
    benchmark::DoNotOptimize(pose.grad().data_ptr<float>());
  }
  state.SetLabel(data.name + " V=" + std::to_string(data.num_vertices()) + " J=" + std::to_string(data.num_joints()) +
                 " threads=" + std::to_string(state.range(0)));
}

void BM_DefaultBody(benchmark::State& state) {
  static const BodyModelData data = default_body();
  run(state, data);
}

void BM_MakeHuman(benchmark::State& state) {
  const auto assets = atu::testing::shared_data_dir() / "makehuman";
  if (!std::filesystem::exists(assets / "3dobjs" / "base.obj")) {
    state.SkipWithError("../shared/data/makehuman not available");
    return;
  }
  static const BodyModelData data = makehuman_body_cached(assets);
  run(state, data);
}

BENCHMARK(BM_DefaultBody)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_MakeHuman)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace atu::body

BENCHMARK_MAIN();
