#include "atu/eval/registration_benchmark.h"

#include <gtest/gtest.h>

#include "atu/body/default_body.h"
#include "atu/core/testing.h"
#include "atu/vision/model_files.h"

namespace atu::eval {
namespace {

namespace fs = std::filesystem;

TEST(RegistrationBenchmark, RecoversShapeAndPoseOfRemeshedNoisyBodies) {
  if (!fs::exists(vision::models_dir() / "pose_landmark_full.tflite")) GTEST_SKIP() << "BlazePose models not installed (run ./setup.sh)";
  const fs::path clip = atu::testing::assimp_models_dir() / "BVH" / "01_01.bvh";
  ATU_REQUIRE_FILE(clip);
  const body::BodyModel model(body::default_body());
  vision::BlazePose pose;
  RegistrationBenchmarkOptions options;
  options.cases = 2;
  options.clips = {clip};
  const RegistrationBenchmarkResult r = benchmark_registration(model, pose, options);
  std::printf("%s\n", r.summary().c_str());
  for (const RegistrationCase& c : r.cases) EXPECT_LT(c.binding_error, 1e-5);
  EXPECT_LT(r.mean_joint_error_m, 0.025);
  EXPECT_LT(r.mean_vertex_error_m, 0.03);
}

}  // namespace
}  // namespace atu::eval
