#include "atu/body/pose_prior.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <numeric>
#include <random>

#include "atu/body/default_body.h"
#include "atu/body/joint_names.h"
#include "atu/body/rotation.h"
#include "atu/core/error.h"
#include "atu/core/testing.h"
#include "atu/io/npy.h"

namespace atu::body {
namespace {

namespace fs = std::filesystem;

std::vector<fs::path> debian_clips() {
  std::vector<fs::path> clips;
  for (const char* name : {"01_01.bvh", "01_03.bvh", "Boxing_Toes.bvh"}) {
    const fs::path p = atu::testing::assimp_models_dir() / "BVH" / name;
    if (fs::exists(p)) clips.push_back(p);
  }
  return clips;
}

TEST(PosePrior, SmallTrainingRunReconstructsHeldOutPosesAndSeparatesRealFromRandom) {
  const std::vector<fs::path> clips = debian_clips();
  if (clips.size() < 3) GTEST_SKIP() << "assimp-testmodels BVH clips not installed";
  const BodyModelData model = default_body();
  const PoseDataset data = make_pose_dataset(model, clips);
  ASSERT_EQ(data.clips.size(), 3u);
  EXPECT_EQ(data.joint_names.size(), 23u);
  // Held-out frames are the last 20% of each clip, not in training.
  int heldout = 0;
  for (const auto& c : data.clips) {
    EXPECT_NEAR(c.training_frames, 0.8 * c.frames, 1.0);
    heldout += c.frames - c.training_frames;
  }
  EXPECT_EQ(data.heldout.size(0), heldout);
  EXPECT_EQ(data.training.size(0), 2 * (std::accumulate(data.clips.begin(), data.clips.end(), 0,
                                                        [](int s, const PoseDataset::Clip& c) { return s + c.training_frames; })));
  PriorTrainingOptions options;
  options.steps = 400;
  options.neurons = 256;
  const PosePrior prior = train_pose_prior(data, options);
  const PriorEvaluation e = evaluate_pose_prior(prior, data.heldout);
  std::printf("held out: %d poses, %.2f deg per joint (p90 %.2f), latent norm real %.2f vs random %.2f, %.3f of random "
              "below the real median\n",
              e.frames, e.reconstruction_error_deg, e.reconstruction_p90_deg, e.real_latent_norm, e.random_latent_norm,
              e.random_closer_fraction);
  EXPECT_LT(e.reconstruction_error_deg, 16.0);
  EXPECT_GT(e.random_latent_norm, 5.0 * e.real_latent_norm);
  EXPECT_LT(e.random_closer_fraction, 0.01);
  // Reproducible from the seed.
  const PosePrior again = train_pose_prior(data, options);
  const torch::Tensor probe = data.heldout.slice(0, 0, 16);
  EXPECT_TRUE(torch::allclose(prior.encode(probe).first, again.encode(probe).first, 1e-4, 1e-4));
}

TEST(PosePrior, WindowsKeptOutOfTrainingAreHeldOutAndRecorded) {
  // Frame i is at i / fps: [1 s, 6 s) at 30 fps is frames 30..179, whole-frame edges exact.
  EXPECT_EQ(window_frames({"a.bvh", 1.0, 6.0}, 30.0), (std::pair<int, int>{30, 180}));
  EXPECT_EQ(window_frames({"a.bvh", 0.99, 1.01}, 30.0), (std::pair<int, int>{30, 31}));
  const std::vector<ClipWindow> windows = {{"01_01.bvh", 1.0, 6.0}, {"x y.bvh", 0.5, 2.25}};
  const std::vector<ClipWindow> back = parse_clip_windows(format_clip_windows(windows));
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back[1].clip, "x y.bvh");
  EXPECT_DOUBLE_EQ(back[1].end_s, 2.25);

  // What a prior saw of a window, from its metadata: 100 frames of a.bvh, [1, 2) s kept out.
  PosePrior prior({"a"}, 8, 4);
  EXPECT_EQ(frames_trained_in(prior, {"a.bvh", 0, 1}), -1);  // no record (a converted VPoser)
  prior.metadata["training_frames"] = "a.bvh\t100\nb.bvh\t10\n";
  prior.metadata["fps"] = "30";
  EXPECT_EQ(frames_trained_in(prior, {"a.bvh", 0.0, 5.0}), 100);
  EXPECT_EQ(frames_trained_in(prior, {"c.bvh", 0.0, 5.0}), 0);  // a clip it never read
  prior.metadata["excluded_windows"] = format_clip_windows({{"a.bvh", 1.0, 2.0}});
  EXPECT_EQ(frames_trained_in(prior, {"a.bvh", 0.0, 5.0}), 70);
  EXPECT_EQ(frames_trained_in(prior, {"a.bvh", 1.0, 2.0}), 0);
  EXPECT_EQ(training_frames_of(prior).at("b.bvh"), 10);

  const fs::path clip = atu::testing::assimp_models_dir() / "BVH" / "01_01.bvh";
  if (!fs::exists(clip)) GTEST_SKIP() << "assimp-testmodels BVH clips not installed";
  PoseDatasetOptions options;
  options.mirror = false;
  const PoseDataset all = make_pose_dataset(default_body(), {clip}, options);
  options.excluded = {{"01_01.bvh", 1.0, 6.0}, {"other.bvh", 0.0, 9.0}};
  const PoseDataset held = make_pose_dataset(default_body(), {clip}, options);
  EXPECT_EQ(held.clips[0].excluded_frames, 150);
  EXPECT_EQ(held.training.size(0), all.training.size(0) - 150);
  EXPECT_EQ(held.heldout.size(0), all.heldout.size(0) + 150);
  // Frames before the window are kept in order, then the training resumes after it.
  EXPECT_TRUE(torch::equal(held.training.slice(0, 0, 30), all.training.slice(0, 0, 30)));
  EXPECT_TRUE(torch::equal(held.training[30], all.training[180]));
  EXPECT_TRUE(torch::equal(held.heldout[0], all.training[30]));
  // The record of what it trained on reads back.
  prior.metadata["training_frames"] = format_training_frames(held);
  EXPECT_EQ(training_frames_of(prior), (std::map<std::string, int>{{"01_01.bvh", held.clips[0].training_frames}}));
}

TEST(PosePrior, SaveLoadRoundTripKeepsTheNetwork) {
  const auto dir = atu::testing::fresh_temp_dir("prior_io");
  std::vector<std::string> names = {"a", "b", "c"};
  torch::manual_seed(3);
  PosePrior prior(names, 16, 8);
  prior.metadata["model"] = "test";
  save_pose_prior(dir / "p.npz", prior);
  const PosePrior back = load_pose_prior(dir / "p.npz");
  EXPECT_EQ(back.joint_names(), names);
  EXPECT_EQ(back.neurons(), 16);
  EXPECT_EQ(back.latent_size(), 8);
  EXPECT_EQ(back.metadata.at("model"), "test");
  const torch::Tensor pose = torch::randn({4, 3, 3}) * 0.3;
  EXPECT_TRUE(torch::allclose(prior.encode(pose).first, back.encode(pose).first, 1e-6, 1e-6));
  const torch::Tensor z = torch::randn({4, 8});
  EXPECT_TRUE(torch::allclose(prior.decode(z), back.decode(z), 1e-5, 1e-5));
}

// A file laid out as a converted VPoser v2 checkpoint: Lightning's "vp_model." prefix, no
// atu keys, 21 joints. Checks the layer mapping and VPoser's 6D convention by hand.
TEST(PosePrior, ReadsVposerV2Weights) {
  const auto dir = atu::testing::fresh_temp_dir("vposer");
  const int K = 21, N = 8, L = 32;
  io::NpzArchive npz;
  std::mt19937 rng(5);
  std::normal_distribution<float> normal(0.0f, 0.3f);
  const auto random = [&](std::vector<int64_t> shape) {
    int64_t n = 1;
    for (int64_t s : shape) n *= s;
    std::vector<float> v(n);
    for (float& x : v) x = normal(rng);
    return io::make_array(shape, v);
  };
  const auto ones = [](int64_t n) { return io::make_array({n}, std::vector<float>(n, 1.0f)); };
  const auto zeros = [](int64_t n) { return io::make_array({n}, std::vector<float>(n, 0.0f)); };
  const std::string p = "vp_model.";
  for (const std::pair<std::string, int64_t> bn : {std::pair<std::string, int64_t>{"encoder_net.1", 3 * K}, {"encoder_net.4", N}}) {
    npz[p + bn.first + ".weight"] = ones(bn.second);
    npz[p + bn.first + ".bias"] = zeros(bn.second);
    npz[p + bn.first + ".running_mean"] = zeros(bn.second);
    npz[p + bn.first + ".running_var"] = ones(bn.second);
    npz[p + bn.first + ".num_batches_tracked"] = io::make_array({}, std::vector<int64_t>{10});
  }
  const auto linear = [&](const std::string& key, int64_t in, int64_t out) {
    npz[p + key + ".weight"] = random({out, in});
    npz[p + key + ".bias"] = random({out});
  };
  linear("encoder_net.2", 3 * K, N);
  linear("encoder_net.6", N, N);
  linear("encoder_net.7", N, N);
  linear("encoder_net.8.mu", N, L);
  linear("encoder_net.8.logvar", N, L);
  linear("decoder_net.0", L, N);
  linear("decoder_net.3", N, N);
  // The last layer outputs a constant: each joint's 3x2 block [[1,0],[0,0],[0,1]] (row-major),
  // whose columns are x and z: the rotation with columns (x, z, x cross z = -y).
  npz[p + "decoder_net.5.weight"] = io::make_array({6 * K, N}, std::vector<float>(6 * K * N, 0.0f));
  std::vector<float> bias;
  for (int k = 0; k < K; ++k) bias.insert(bias.end(), {1, 0, 0, 0, 0, 1});
  npz[p + "decoder_net.5.bias"] = io::make_array({6 * K}, bias);
  io::write_npz(dir / "vposer.npz", npz);

  const PosePrior prior = load_pose_prior(dir / "vposer.npz");
  ASSERT_EQ(prior.num_joints(), 21);
  EXPECT_EQ(prior.joint_names().front(), "left_hip");
  EXPECT_EQ(prior.joint_names().back(), "right_wrist");
  EXPECT_EQ(prior.latent_size(), 32);
  const torch::Tensor R = prior.decode_matrices(torch::zeros({1, L}))[0][0];
  const torch::Tensor expected = torch::tensor({1.0f, 0.0f, 0.0f, 0.0f, 0.0f, -1.0f, 0.0f, 1.0f, 0.0f}).view({3, 3});
  EXPECT_TRUE(torch::allclose(R, expected, 1e-6, 1e-6)) << R;
  // The encoder is the VPoser stack: check mu against a hand evaluation in eval mode.
  const torch::Tensor pose = torch::randn({2, K, 3}) * 0.2;
  const auto w = [&](const std::string& key) {
    const io::NpyArray& a = npz.at(p + key);
    std::vector<float> v = a.values<float>();
    return torch::from_blob(v.data(), a.shape, torch::kFloat32).clone();
  };
  const double eps = 1e-5;  // BatchNorm's, with unit variance and zero mean
  torch::Tensor x = pose.reshape({2, -1}) / std::sqrt(1.0 + eps);
  x = torch::leaky_relu(torch::addmm(w("encoder_net.2.bias"), x, w("encoder_net.2.weight").t()), 0.01) / std::sqrt(1.0 + eps);
  x = torch::addmm(w("encoder_net.6.bias"), x, w("encoder_net.6.weight").t());
  x = torch::addmm(w("encoder_net.7.bias"), x, w("encoder_net.7.weight").t());
  const torch::Tensor mu = torch::addmm(w("encoder_net.8.mu.bias"), x, w("encoder_net.8.mu.weight").t());
  EXPECT_TRUE(torch::allclose(prior.encode(pose).first, mu, 1e-5, 1e-5));
}

TEST(PosePrior, MirrorSwapsSidesAndReflects) {
  const std::vector<std::string> names = {"left_hip", "right_hip", "spine1", "LHipJoint", "RHipJoint", "lhand", "rhand", "LeftArm", "RightArm", "Neck"};
  const std::vector<int> m = mirror_joints(names);
  EXPECT_EQ(m, (std::vector<int>{1, 0, 2, 4, 3, 6, 5, 8, 7, 9}));
  const torch::Tensor pose = torch::randn({5, 10, 3});
  EXPECT_TRUE(torch::allclose(mirror_poses(mirror_poses(pose, m), m), pose));
  // The mirror of a rotation is M R M with M = diag(-1, 1, 1).
  const torch::Tensor Mx = torch::diag(torch::tensor({-1.0f, 1.0f, 1.0f}));
  const torch::Tensor R = axis_angle_to_matrix(pose[0][2]);
  EXPECT_TRUE(torch::allclose(axis_angle_to_matrix(mirror_poses(pose, m)[0][2]), Mx.matmul(R).matmul(Mx), 1e-5, 1e-5));
}

TEST(PosePrior, BadFilesGetClearErrors) {
  const auto dir = atu::testing::fresh_temp_dir("prior_bad");
  io::NpzArchive npz;
  npz["encoder_net.2.weight"] = io::make_array({4, 9}, std::vector<float>(36, 0.0f));
  io::write_npz(dir / "bad.npz", npz);
  try {
    load_pose_prior(dir / "bad.npz");
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.npz"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("encoder_net.8.mu.weight"), std::string::npos);
  }
}

TEST(PosePrior, InstalledPriorIsFoundForTheDefaultBodyOnly) {
  const auto dir = atu::testing::fresh_temp_dir("prior_installed");
  const char* before = std::getenv("ATU_DATA_DIR");
  const std::string saved = before ? before : "";
  ::setenv("ATU_DATA_DIR", dir.c_str(), 1);
  EXPECT_TRUE(installed_pose_prior("default").empty());  // setup.sh has not trained it
  std::filesystem::create_directories(dir / "models");
  save_pose_prior(dir / "models" / "pose-prior-default-v2.npz", PosePrior({"a"}, 8, 4));
  EXPECT_EQ(installed_pose_prior("default"), dir / "models" / "pose-prior-default-v2.npz");
  EXPECT_TRUE(installed_pose_prior("makehuman").empty());  // its joints differ
  EXPECT_TRUE(installed_pose_prior("smpl:/x/SMPL_NEUTRAL.npz").empty());
  if (before) ::setenv("ATU_DATA_DIR", saved.c_str(), 1);
  else ::unsetenv("ATU_DATA_DIR");
}

}  // namespace
}  // namespace atu::body
