#include "atu/eval/registration_benchmark.h"

#include <gtest/gtest.h>

#include "atu/body/default_body.h"
#include "atu/body/model_spec.h"
#include "atu/body/test_models.h"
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

// One remeshed, noisy case for another body model source.
RegistrationBenchmarkResult one_case(const body::BodyModel& model, const body::PosePrior* prior = nullptr,
                                     const fit::RegistrationOptions& registration = {}) {
  vision::BlazePose pose;
  RegistrationBenchmarkOptions options;
  options.cases = 1;
  options.seed = 5;
  options.clips = {atu::testing::assimp_models_dir() / "BVH" / "01_01.bvh"};
  options.prior = prior;
  options.registration = registration;
  const RegistrationBenchmarkResult r = benchmark_registration(model, pose, options);
  std::printf("%s\n", r.summary().c_str());
  return r;
}

bool have_inputs() {
  return fs::exists(vision::models_dir() / "pose_landmark_full.tflite") &&
         fs::exists(atu::testing::assimp_models_dir() / "BVH" / "01_01.bvh");
}

TEST(RegistrationBenchmark, MakeHumanModel) {
  if (!have_inputs()) GTEST_SKIP() << "BlazePose models or assimp-testmodels not installed (run ./setup.sh)";
  const fs::path assets = atu::testing::shared_data_dir() / "makehuman";
  ATU_REQUIRE_FILE(assets);
  const body::BodyModel model(body::load_body_model("makehuman:" + assets.string()));
  const RegistrationBenchmarkResult r = one_case(model);
  EXPECT_LT(r.mean_joint_error_m, 0.03);
  EXPECT_LT(r.mean_vertex_error_m, 0.03);
  EXPECT_LT(r.cases[0].binding_error, 1e-5);
}

TEST(RegistrationBenchmark, SmplNpzModelWrittenByTheTest) {
  if (!have_inputs()) GTEST_SKIP() << "BlazePose models or assimp-testmodels not installed (run ./setup.sh)";
  // The default body in the official SMPL file layout, loaded through the smpl: spec.
  const fs::path path = atu::testing::fresh_temp_dir("registration_smpl") / "smpl_layout.npz";
  body::BodyModelData smpl_layout = body::default_body();
  smpl_layout.pose_correctives = MatXf::Zero(3 * smpl_layout.num_vertices(), 9 * 23);  // SMPL files always hold posedirs
  body::testing::write_smpl_npz(path, smpl_layout, false);
  const body::BodyModel model(body::load_body_model("smpl:" + path.string()));
  const RegistrationBenchmarkResult r = one_case(model);
  EXPECT_LT(r.mean_joint_error_m, 0.03);
  EXPECT_LT(r.mean_vertex_error_m, 0.03);
}

TEST(RegistrationBenchmark, InThePriorsLatentThenFreeForTheSurface) {
  if (!have_inputs()) GTEST_SKIP() << "BlazePose models or assimp-testmodels not installed (run ./setup.sh)";
  const body::BodyModel model(body::default_body());
  const fs::path clip = atu::testing::assimp_models_dir() / "BVH" / "01_01.bvh";
  body::PriorTrainingOptions training;
  training.steps = 300;
  training.neurons = 128;
  const body::PosePrior prior = body::train_pose_prior(body::make_pose_dataset(model.data(), {clip}), training);
  fit::RegistrationOptions latent_only;
  latent_only.free_pose_for_surface = false;
  const RegistrationBenchmarkResult in_latent = one_case(model, &prior, latent_only);
  // In the latent throughout, a short-trained prior on one clip bounds the pose.
  EXPECT_LT(in_latent.mean_joint_error_m, 0.04);
  EXPECT_LT(in_latent.mean_vertex_error_m, 0.04);
  // Freed for the surface stage (the default), the fit reaches what the decoder cannot.
  const RegistrationBenchmarkResult freed = one_case(model, &prior);
  EXPECT_LT(freed.mean_joint_error_m, in_latent.mean_joint_error_m);
  EXPECT_LT(freed.mean_vertex_error_m, in_latent.mean_vertex_error_m);
  EXPECT_LT(freed.mean_joint_error_m, 0.025);
}

}  // namespace
}  // namespace atu::eval
