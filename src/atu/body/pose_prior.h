// An open VPoser-style pose prior: a variational autoencoder of body poses with VPoser v2's
// architecture (Pavlakos et al. 2019; v2 by Ghorbani), so the paper's latent regulariser
// L_theta = ||z|| works the same whether the weights are atu's own (trained on open mocap by
// `atu prior train`) or the official VPoser v2 ones a SMPL user has.
//
//   encoder: BN(3K) -> Linear(3K,N) -> LeakyReLU -> BN(N) -> Dropout(0.1) -> Linear(N,N)
//            -> Linear(N,N) -> mu = Linear(N,L), scale = softplus(Linear(N,L))
//   decoder: Linear(L,N) -> LeakyReLU -> Dropout(0.1) -> Linear(N,N) -> LeakyReLU
//            -> Linear(N,6K) -> per joint a 3x2 matrix (row-major) -> Gram-Schmidt rotation
//
// K joints (axis-angle in, rotation matrices out), N = 512 neurons, L = 32 latent dimensions.
// Files are .npz with VPoser's state-dict keys (encoder_net.1.weight, ..., decoder_net.5.bias)
// and atu's metadata keys (atu_joint_names, ...). VPoser v2's checkpoint converts to that
// layout once with numpy (README: "SMPL users").
#pragma once

#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "atu/body/body_model_data.h"

namespace atu::body {

class PosePrior {
 public:
  // joint_names: the K model joints the prior covers, in order.
  PosePrior(std::vector<std::string> joint_names, int neurons = 512, int latent = 32);
  ~PosePrior();
  PosePrior(PosePrior&&) noexcept;
  PosePrior& operator=(PosePrior&&) noexcept;

  const std::vector<std::string>& joint_names() const { return joint_names_; }
  int num_joints() const { return static_cast<int>(joint_names_.size()); }
  int neurons() const { return neurons_; }
  int latent_size() const { return latent_; }

  // pose (B,K,3) float32 axis-angle -> mean and scale (B,L) of q(z | pose). Differentiable.
  std::pair<torch::Tensor, torch::Tensor> encode(const torch::Tensor& pose) const;
  // z (B,L) -> rotations (B,K,3,3) / axis-angle (B,K,3). Differentiable.
  torch::Tensor decode_matrices(const torch::Tensor& z) const;
  torch::Tensor decode(const torch::Tensor& z) const;

  // Indices of the prior's joints among a model's joints; throws atu::Error (kBadValue)
  // naming the prior when the model lacks one.
  std::vector<int64_t> model_joints(const BodyModelData& model) const;

  void set_training(bool training);  // dropout and batch statistics on/off
  std::vector<torch::Tensor> parameters() const;

  std::map<std::string, std::string> metadata;  // provenance, training data, evaluation

  struct Net;

 private:
  std::vector<std::string> joint_names_;
  int neurons_, latent_;
  std::shared_ptr<Net> net_;
  friend void save_pose_prior(const std::filesystem::path&, const PosePrior&);
  friend PosePrior load_pose_prior(const std::filesystem::path&, const std::vector<std::string>*);
};

// Atomic, deterministic.
void save_pose_prior(const std::filesystem::path& path, const PosePrior& prior);
// The prior setup.sh trains for the built-in default body (`atu prior train --hold-out
// benchmark` on Debian's clips): data_dir()/models/pose-prior-default-v2.npz (v1 trained on
// the tracking benchmark's windows too). The commands that fit a
// body use it when no --prior is given; empty when model_spec is not "default" or the file
// is absent.
std::filesystem::path installed_pose_prior(const std::string& model_spec);
// Reads atu's priors and converted VPoser v2 weights (keys with or without "vp_model.").
// A VPoser file has no joint names: it covers SMPL's body joints 1..21 (left_hip ... right_wrist),
// unless `joint_names` says otherwise. Throws atu::Error naming the file and the key.
PosePrior load_pose_prior(const std::filesystem::path& path, const std::vector<std::string>* joint_names = nullptr);

// A stretch of a clip kept out of a prior's training: a benchmark's test motion, so the
// prior regularising a track has not seen the motion it is scored on.
struct ClipWindow {
  std::string clip;  // file name of the BVH ("01_01.bvh")
  double start_s = 0, end_s = 0;
};
// The frames of a clip sampled at fps (frame i at i / fps) that lie in [start_s, end_s):
// [first, last).
std::pair<int, int> window_frames(const ClipWindow& window, double fps);
// As stored in a prior's metadata ("excluded_windows"): one "clip\tstart\tend" line each.
std::string format_clip_windows(const std::vector<ClipWindow>& windows);
std::vector<ClipWindow> parse_clip_windows(const std::string& text);
// The "training_frames" metadata: clip file name -> frames [0, n) the prior trained on
// (less its excluded windows); empty when the prior does not record it.
std::map<std::string, int> training_frames_of(const PosePrior& prior);
// How many frames of `window` the prior trained on, from its metadata (training_frames, fps,
// excluded_windows as `atu prior train` writes them); -1 when the prior does not record
// its training data (a converted VPoser, whose AMASS data includes CMU's clips).
int frames_trained_in(const PosePrior& prior, const ClipWindow& window);

// Training data: retargeted mocap poses of one model, split in time per clip.
struct PoseDataset {
  struct Clip {
    std::string name;           // file name of the BVH
    int frames = 0;
    int training_frames = 0;    // the first ones; the rest are held out
    int excluded_frames = 0;    // of the first ones, in PoseDatasetOptions::excluded: held out too
  };
  std::vector<std::string> joint_names;  // (K)
  std::vector<Clip> clips;
  torch::Tensor training;  // (N,K,3) float32 axis-angle (mirrored copies included when asked)
  torch::Tensor heldout;   // (M,K,3)
};

struct PoseDatasetOptions {
  double fps = 30.0;
  double heldout_fraction = 0.2;  // the last part of each clip
  bool mirror = true;             // add left-right mirrored copies of the training poses
  // Clips listed here (by file name) were used in training by a prior being evaluated: only
  // their held-out tail is used; other clips are held out entirely.
  const std::map<std::string, int>* training_frames_of = nullptr;
  // Windows kept out of training (they join the held-out poses).
  std::vector<ClipWindow> excluded;
};

PoseDataset make_pose_dataset(const BodyModelData& model, const std::vector<std::filesystem::path>& bvh_files,
                              const PoseDatasetOptions& options = {});
// The "training_frames" metadata of a prior trained on `data` (one "clip\tframes" line per
// clip), which training_frames_of reads.
std::string format_training_frames(const PoseDataset& data);

// For each joint, its left-right mirror by name (left_/right_, Left/Right, L/R prefixes), or itself.
std::vector<int> mirror_joints(const std::vector<std::string>& names);
// Poses (N,K,3) reflected through the body's sagittal plane (x -> -x), joints swapped.
torch::Tensor mirror_poses(const torch::Tensor& poses, const std::vector<int>& mirror);

struct PriorTrainingOptions {
  int steps = 4000;
  int batch = 256;
  double learning_rate = 1e-3;
  double kl_weight = 5e-3;  // VPoser v2's
  int neurons = 512;
  int latent = 32;
  uint64_t seed = 0;
};

PosePrior train_pose_prior(const PoseDataset& data, const PriorTrainingOptions& options = {});

struct PriorEvaluation {
  int frames = 0;
  double reconstruction_error_deg = 0;  // mean geodesic angle per joint, decode(mean(encode(x)))
  double reconstruction_p90_deg = 0;    // 90th percentile of the per-pose mean
  double real_latent_norm = 0;          // mean ||mu|| of real poses
  double random_latent_norm = 0;        // of poses with uniformly random joint rotations
  double random_closer_fraction = 0;    // random poses with ||mu|| below the real median
};

// poses (M,K,3); random poses drawn with `seed`.
PriorEvaluation evaluate_pose_prior(const PosePrior& prior, const torch::Tensor& poses, uint64_t seed = 1);

}  // namespace atu::body
