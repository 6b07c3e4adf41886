// Forward + backward of each body model for a batch of 8 (the tracker's batch): the whole mesh,
// and the keypoints alone (BodyModel::keypoints, the tracker's warm-up).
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

void run(benchmark::State& state, const BodyModelData& data, bool keypoints_only = false) {
  configure_runtime();
  at::set_num_threads(static_cast<int>(state.range(0)));
  const BodyModel model(data);
  torch::manual_seed(0);
  const int64_t b = 8;
  for (auto _ : state) {
    torch::Tensor betas = torch::randn({b, model.num_shapes()}).requires_grad_(true);
    torch::Tensor pose = (torch::randn({b, model.num_joints(), 3}) * 0.3).requires_grad_(true);
    if (keypoints_only) {
      const BodyKeypoints k = model.keypoints(betas, pose);
      (k.blazepose.square().sum() + k.smpl.sum()).backward();
    } else {
      const BodyOutput out = model.forward(betas, pose);
      (out.vertices.square().sum() + out.joints.sum()).backward();
    }
    benchmark::DoNotOptimize(pose.grad().data_ptr<float>());
  }
  const int64_t skinned = keypoints_only ? model.keypoint_vertices().size(0) : data.num_vertices();
  state.SetLabel(data.name + " V=" + std::to_string(skinned) + " J=" + std::to_string(data.num_joints()) +
                 " threads=" + std::to_string(state.range(0)));
}

void BM_DefaultBody(benchmark::State& state) {
  static const BodyModelData data = default_body();
  run(state, data);
}

void BM_DefaultBodyKeypoints(benchmark::State& state) {
  static const BodyModelData data = default_body();
  run(state, data, true);
}

void run_makehuman(benchmark::State& state, bool keypoints_only) {
  const auto assets = atu::testing::shared_data_dir() / "makehuman";
  if (!std::filesystem::exists(assets / "3dobjs" / "base.obj")) {
    state.SkipWithError("../shared/data/makehuman not available");
    return;
  }
  static const BodyModelData data = makehuman_body_cached(assets);
  run(state, data, keypoints_only);
}

void BM_MakeHuman(benchmark::State& state) { run_makehuman(state, false); }
void BM_MakeHumanKeypoints(benchmark::State& state) { run_makehuman(state, true); }

BENCHMARK(BM_DefaultBody)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_DefaultBodyKeypoints)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_MakeHuman)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_MakeHumanKeypoints)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace atu::body

BENCHMARK_MAIN();
