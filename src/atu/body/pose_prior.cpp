#include "atu/body/pose_prior.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <sstream>

#include "atu/body/joint_names.h"
#include "atu/body/retarget.h"
#include "atu/body/rotation.h"
#include "atu/core/error.h"
#include "atu/core/log.h"
#include "atu/core/paths.h"
#include "atu/core/progress.h"
#include "atu/io/bvh.h"
#include "atu/io/npy.h"

namespace atu::body {

namespace nn = torch::nn;

struct PosePrior::Net : nn::Module {
  Net(int joints, int neurons, int latent) {
    const int in = joints * 3;
    enc_bn0 = register_module("enc_bn0", nn::BatchNorm1d(in));
    enc_fc0 = register_module("enc_fc0", nn::Linear(in, neurons));
    enc_bn1 = register_module("enc_bn1", nn::BatchNorm1d(neurons));
    enc_drop = register_module("enc_drop", nn::Dropout(0.1));
    enc_fc1 = register_module("enc_fc1", nn::Linear(neurons, neurons));
    enc_fc2 = register_module("enc_fc2", nn::Linear(neurons, neurons));
    enc_mu = register_module("enc_mu", nn::Linear(neurons, latent));
    enc_logvar = register_module("enc_logvar", nn::Linear(neurons, latent));
    dec_fc0 = register_module("dec_fc0", nn::Linear(latent, neurons));
    dec_drop = register_module("dec_drop", nn::Dropout(0.1));
    dec_fc1 = register_module("dec_fc1", nn::Linear(neurons, neurons));
    dec_out = register_module("dec_out", nn::Linear(neurons, joints * 6));
  }

  // VPoser v2's state-dict name of each parameter and buffer.
  std::vector<std::pair<std::string, torch::Tensor>> state() {
    std::vector<std::pair<std::string, torch::Tensor>> s;
    const auto linear = [&](const std::string& key, nn::Linear& l) {
      s.emplace_back(key + ".weight", l->weight);
      s.emplace_back(key + ".bias", l->bias);
    };
    const auto batch_norm = [&](const std::string& key, nn::BatchNorm1d& b) {
      s.emplace_back(key + ".weight", b->weight);
      s.emplace_back(key + ".bias", b->bias);
      s.emplace_back(key + ".running_mean", b->running_mean);
      s.emplace_back(key + ".running_var", b->running_var);
    };
    batch_norm("encoder_net.1", enc_bn0);
    linear("encoder_net.2", enc_fc0);
    batch_norm("encoder_net.4", enc_bn1);
    linear("encoder_net.6", enc_fc1);
    linear("encoder_net.7", enc_fc2);
    linear("encoder_net.8.mu", enc_mu);
    linear("encoder_net.8.logvar", enc_logvar);
    linear("decoder_net.0", dec_fc0);
    linear("decoder_net.3", dec_fc1);
    linear("decoder_net.5", dec_out);
    return s;
  }

  nn::BatchNorm1d enc_bn0{nullptr}, enc_bn1{nullptr};
  nn::Linear enc_fc0{nullptr}, enc_fc1{nullptr}, enc_fc2{nullptr}, enc_mu{nullptr}, enc_logvar{nullptr};
  nn::Linear dec_fc0{nullptr}, dec_fc1{nullptr}, dec_out{nullptr};
  nn::Dropout enc_drop{nullptr}, dec_drop{nullptr};
};

namespace {

constexpr const char* kStage = "pose prior";
constexpr double kLeakySlope = 0.01;  // torch's LeakyReLU default, as VPoser uses

// VPoser's 6D layout: a row-major 3x2 matrix whose columns are the first two basis vectors.
torch::Tensor vposer_6d_to_matrix(const torch::Tensor& d6) {  // (...,6) -> (...,3,3)
  const torch::Tensor m = d6.reshape({-1, 3, 2});
  const torch::Tensor columns = torch::cat({m.select(2, 0), m.select(2, 1)}, 1);  // (n,6): col0, col1
  std::vector<int64_t> shape(d6.sizes().begin(), d6.sizes().end() - 1);
  shape.push_back(3);
  shape.push_back(3);
  return rotation_6d_to_matrix(columns).reshape(shape);
}

std::string swap_side(const std::string& name) {
  const std::pair<const char*, const char*> pairs[] = {{"left", "right"}, {"Left", "Right"}, {"LEFT", "RIGHT"}};
  for (const auto& [a, b] : pairs) {
    size_t p = name.find(a);
    if (p != std::string::npos) return name.substr(0, p) + b + name.substr(p + std::strlen(a));
    p = name.find(b);
    if (p != std::string::npos) return name.substr(0, p) + a + name.substr(p + std::strlen(b));
  }
  // LHipJoint / RThumb and lhand / rhand style prefixes.
  if (name.size() > 1 && (name[0] == 'L' || name[0] == 'R') && std::isupper(static_cast<unsigned char>(name[1]))) {
    return std::string(1, name[0] == 'L' ? 'R' : 'L') + name.substr(1);
  }
  if (name.size() > 1 && (name[0] == 'l' || name[0] == 'r')) return std::string(1, name[0] == 'l' ? 'r' : 'l') + name.substr(1);
  return name;
}

}  // namespace

PosePrior::PosePrior(std::vector<std::string> joint_names, int neurons, int latent)
    : joint_names_(std::move(joint_names)), neurons_(neurons), latent_(latent) {
  if (joint_names_.empty() || neurons < 1 || latent < 1) {
    fail(ErrorCode::kBadValue, kStage, "", "a prior needs joints, neurons and a latent size");
  }
  net_ = std::make_shared<Net>(num_joints(), neurons, latent);
  net_->eval();
}

PosePrior::~PosePrior() = default;
PosePrior::PosePrior(PosePrior&&) noexcept = default;
PosePrior& PosePrior::operator=(PosePrior&&) noexcept = default;

std::pair<torch::Tensor, torch::Tensor> PosePrior::encode(const torch::Tensor& pose) const {
  TORCH_CHECK(pose.dim() == 3 && pose.size(1) == num_joints() && pose.size(2) == 3, "pose must be (B,K,3)");
  Net& n = *net_;
  torch::Tensor x = n.enc_bn0(pose.reshape({pose.size(0), -1}));
  x = torch::leaky_relu(n.enc_fc0(x), kLeakySlope);
  x = n.enc_drop(n.enc_bn1(x));
  x = n.enc_fc2(n.enc_fc1(x));
  return {n.enc_mu(x), torch::softplus(n.enc_logvar(x))};
}

torch::Tensor PosePrior::decode_matrices(const torch::Tensor& z) const {
  Net& n = *net_;
  torch::Tensor x = n.dec_drop(torch::leaky_relu(n.dec_fc0(z), kLeakySlope));
  x = n.dec_out(torch::leaky_relu(n.dec_fc1(x), kLeakySlope));
  return vposer_6d_to_matrix(x.reshape({z.size(0), num_joints(), 6}));
}

torch::Tensor PosePrior::decode(const torch::Tensor& z) const { return matrix_to_axis_angle(decode_matrices(z)); }

std::vector<int64_t> PosePrior::model_joints(const BodyModelData& model) const {
  std::vector<int64_t> index;
  for (const std::string& name : joint_names_) {
    const int j = model.joint_index(name);
    if (j < 0) {
      fail(ErrorCode::kBadValue, kStage, metadata.count("source") ? metadata.at("source") : "",
           "the prior covers joint '{}', which model {} does not have", name, model.name);
    }
    index.push_back(j);
  }
  return index;
}

void PosePrior::set_training(bool training) { net_->train(training); }

std::vector<torch::Tensor> PosePrior::parameters() const { return net_->parameters(); }

void save_pose_prior(const std::filesystem::path& path, const PosePrior& prior) {
  io::NpzArchive npz;
  for (const auto& [key, t] : prior.net_->state()) {
    const torch::Tensor c = t.detach().to(torch::kFloat32).contiguous();
    npz[key] = io::make_array(std::vector<int64_t>(c.sizes().begin(), c.sizes().end()),
                              std::vector<float>(c.data_ptr<float>(), c.data_ptr<float>() + c.numel()));
  }
  npz["atu_joint_names"] = io::make_text_lines(prior.joint_names());
  npz["atu_neurons"] = io::make_array({}, std::vector<int32_t>{prior.neurons()});
  npz["atu_latent"] = io::make_array({}, std::vector<int32_t>{prior.latent_size()});
  for (const auto& [k, v] : prior.metadata) npz["atu_meta_" + k] = io::make_text(v);
  io::write_npz(path, npz);
}

std::filesystem::path installed_pose_prior(const std::string& model_spec) {
  if (model_spec != "default") return {};
  const std::filesystem::path path = data_dir() / "models" / "pose-prior-default-v2.npz";
  return std::filesystem::exists(path) ? path : std::filesystem::path();
}

PosePrior load_pose_prior(const std::filesystem::path& path, const std::vector<std::string>* joint_names) {
  io::NpzArchive npz = io::read_npz(path);
  // Lightning checkpoints prefix the module name.
  io::NpzArchive stripped;
  for (auto& [k, v] : npz) stripped[k.rfind("vp_model.", 0) == 0 ? k.substr(9) : k] = std::move(v);
  npz = std::move(stripped);
  const io::NpyArray& mu = io::require(npz, "encoder_net.8.mu.weight", path);
  const io::NpyArray& fc0 = io::require(npz, "encoder_net.2.weight", path);
  if (mu.shape.size() != 2 || fc0.shape.size() != 2 || fc0.shape[1] % 3 != 0) {
    fail(ErrorCode::kBadFormat, kStage, path.string(), "encoder weights have unexpected shapes");
  }
  const int latent = static_cast<int>(mu.shape[0]);
  const int neurons = static_cast<int>(fc0.shape[0]);
  const int joints = static_cast<int>(fc0.shape[1] / 3);
  std::vector<std::string> names;
  if (joint_names) {
    names = *joint_names;
  } else if (npz.count("atu_joint_names")) {
    names = npz.at("atu_joint_names").text_lines();
  } else {
    for (int j = 1; j <= 21; ++j) names.push_back(kSmplJointNames[j]);  // VPoser v2: SMPL body joints
  }
  if (static_cast<int>(names.size()) != joints) {
    fail(ErrorCode::kBadFormat, kStage, path.string(), "the weights are for {} joints, {} joint names given", joints,
         names.size());
  }
  PosePrior prior(names, neurons, latent);
  torch::NoGradGuard no_grad;
  for (auto& [key, t] : prior.net_->state()) {
    const io::NpyArray& a = io::require(npz, key, path);
    if (a.shape != std::vector<int64_t>(t.sizes().begin(), t.sizes().end())) {
      fail(ErrorCode::kBadFormat, kStage, path.string(), "key '{}' has the wrong shape for a prior of {} joints, {} neurons, {} latent",
           key, joints, neurons, latent);
    }
    std::vector<float> v = a.values<float>(path.string() + ":" + key);
    for (float x : v) {
      if (!std::isfinite(x)) fail(ErrorCode::kBadValue, kStage, path.string(), "key '{}' holds a non-finite value", key);
    }
    t.copy_(torch::from_blob(v.data(), t.sizes(), torch::kFloat32));
  }
  for (const auto& [k, v] : npz) {
    if (k.rfind("atu_meta_", 0) == 0) prior.metadata[k.substr(9)] = v.text();
  }
  prior.metadata["source"] = path.string();
  return prior;
}

std::vector<int> mirror_joints(const std::vector<std::string>& names) {
  std::vector<int> mirror(names.size());
  for (size_t j = 0; j < names.size(); ++j) {
    const std::string other = swap_side(names[j]);
    const auto it = std::find(names.begin(), names.end(), other);
    mirror[j] = it == names.end() ? static_cast<int>(j) : static_cast<int>(it - names.begin());
  }
  return mirror;
}

torch::Tensor mirror_poses(const torch::Tensor& poses, const std::vector<int>& mirror) {
  const torch::Tensor index = torch::tensor(std::vector<int64_t>(mirror.begin(), mirror.end()), torch::kInt64);
  // Reflection M = diag(-1,1,1): M R M has axis-angle (x, -y, -z).
  return poses.index_select(1, index) * torch::tensor({1.0f, -1.0f, -1.0f}, poses.options());
}

std::pair<int, int> window_frames(const ClipWindow& window, double fps) {
  // Frame i is in the window when start <= i / fps < end; the epsilon keeps a boundary
  // that is a whole frame (1.0 s at 30 fps) from rounding either way.
  const auto first_at_or_after = [fps](double t) { return static_cast<int>(std::ceil(t * fps - 1e-6)); };
  return {first_at_or_after(window.start_s), first_at_or_after(window.end_s)};
}

std::string format_clip_windows(const std::vector<ClipWindow>& windows) {
  std::string text;
  for (const ClipWindow& w : windows) text += fmt::format("{}\t{:.4f}\t{:.4f}\n", w.clip, w.start_s, w.end_s);
  return text;
}

std::vector<ClipWindow> parse_clip_windows(const std::string& text) {
  std::vector<ClipWindow> windows;
  std::stringstream lines(text);
  std::string line;
  while (std::getline(lines, line)) {
    std::stringstream fields(line);
    ClipWindow w;
    if (std::getline(fields, w.clip, '\t') && fields >> w.start_s >> w.end_s) windows.push_back(w);
  }
  return windows;
}

namespace {
// Per frame of [0, trained) of `clip`: 1 unless an excluded window covers it.
std::vector<uint8_t> training_mask(const std::string& clip, int trained, const std::vector<ClipWindow>& excluded,
                                   double fps) {
  std::vector<uint8_t> kept(std::max(trained, 0), 1);
  for (const ClipWindow& w : excluded) {
    if (w.clip != clip) continue;
    const auto [first, last] = window_frames(w, fps);
    for (int i = std::max(first, 0); i < std::min(last, trained); ++i) kept[i] = 0;
  }
  return kept;
}
}  // namespace

std::string format_training_frames(const PoseDataset& data) {
  std::string text;
  for (const PoseDataset::Clip& c : data.clips) text += c.name + "\t" + std::to_string(c.training_frames) + "\n";
  return text;
}

std::map<std::string, int> training_frames_of(const PosePrior& prior) {
  std::map<std::string, int> trained;
  const auto it = prior.metadata.find("training_frames");
  if (it == prior.metadata.end()) return trained;
  std::stringstream lines(it->second);
  std::string line;
  while (std::getline(lines, line)) {
    const size_t tab = line.find('\t');
    if (tab != std::string::npos) trained[line.substr(0, tab)] = std::stoi(line.substr(tab + 1));
  }
  return trained;
}

int frames_trained_in(const PosePrior& prior, const ClipWindow& window) {
  const auto fps_entry = prior.metadata.find("fps");
  if (!prior.metadata.count("training_frames") || fps_entry == prior.metadata.end()) return -1;
  const double fps = std::stod(fps_entry->second);
  const std::map<std::string, int> training = training_frames_of(prior);
  const auto clip = training.find(window.clip);
  const int trained = clip == training.end() ? 0 : clip->second;  // frames [0, trained) of the clip
  std::vector<ClipWindow> excluded;
  if (const auto it = prior.metadata.find("excluded_windows"); it != prior.metadata.end()) {
    excluded = parse_clip_windows(it->second);
  }
  const std::vector<uint8_t> kept = training_mask(window.clip, trained, excluded, fps);
  const auto [first, last] = window_frames(window, fps);
  int count = 0;
  for (int i = std::max(first, 0); i < std::min(last, trained); ++i) count += kept[i];
  return count;
}

PoseDataset make_pose_dataset(const BodyModelData& model, const std::vector<std::filesystem::path>& bvh_files,
                              const PoseDatasetOptions& options) {
  if (bvh_files.empty()) fail(ErrorCode::kBadValue, kStage, "", "no mocap clips given");
  PoseDataset data;
  for (int j = 1; j < model.num_joints(); ++j) data.joint_names.push_back(model.joint_names[j]);
  std::vector<torch::Tensor> training, heldout;
  for (const auto& file : bvh_files) {
    const io::BvhMotion bvh = io::read_bvh(file);
    const BodyMotion motion = retarget_bvh(bvh, model, {options.fps, 0.0, -1.0});
    // Principal axis-angle (angle <= pi), the encoder's input range.
    const torch::Tensor pose =
        matrix_to_axis_angle(axis_angle_to_matrix(motion.pose.slice(1, 1))).contiguous();  // (F,K,3)
    PoseDataset::Clip clip;
    clip.name = file.filename().string();
    clip.frames = static_cast<int>(pose.size(0));
    if (options.training_frames_of) {
      const auto it = options.training_frames_of->find(clip.name);
      clip.training_frames = it == options.training_frames_of->end() ? 0 : std::min(it->second, clip.frames);
    } else {
      clip.training_frames = static_cast<int>(std::floor(clip.frames * (1.0 - options.heldout_fraction)));
    }
    const std::vector<uint8_t> keep = training_mask(clip.name, clip.training_frames, options.excluded, options.fps);
    std::vector<int64_t> kept, dropped;
    for (int i = 0; i < clip.training_frames; ++i) (keep[i] ? kept : dropped).push_back(i);
    clip.excluded_frames = static_cast<int>(dropped.size());
    training.push_back(pose.index_select(0, torch::tensor(kept, torch::kInt64)));
    heldout.push_back(pose.index_select(0, torch::tensor(dropped, torch::kInt64)));
    heldout.push_back(pose.slice(0, clip.training_frames));
    data.clips.push_back(clip);
  }
  data.training = torch::cat(training);
  data.heldout = torch::cat(heldout);
  if (options.mirror && data.training.size(0) > 0) {
    data.training = torch::cat({data.training, mirror_poses(data.training, mirror_joints(data.joint_names))});
  }
  return data;
}

PosePrior train_pose_prior(const PoseDataset& data, const PriorTrainingOptions& options) {
  const int64_t n = data.training.size(0);
  if (n < 2) fail(ErrorCode::kBadValue, kStage, "", "too few training poses ({})", n);
  torch::manual_seed(options.seed);
  PosePrior prior(data.joint_names, options.neurons, options.latent);
  prior.set_training(true);
  torch::optim::Adam optimizer(prior.parameters(), torch::optim::AdamOptions(options.learning_rate));
  const torch::Tensor target_all = axis_angle_to_matrix(data.training);  // (N,K,3,3)
  const int64_t batch = std::min<int64_t>(options.batch, n);
  Progress progress("train prior", options.steps);
  double smoothed = 0.0;
  for (int step = 0; step < options.steps; ++step) {
    // Cosine decay to a tenth of the rate.
    const double lr = options.learning_rate * (0.1 + 0.9 * 0.5 * (1.0 + std::cos(M_PI * step / options.steps)));
    for (auto& group : optimizer.param_groups()) static_cast<torch::optim::AdamOptions&>(group.options()).lr(lr);
    const torch::Tensor index = torch::randint(n, {batch}, torch::kInt64);
    const torch::Tensor x = data.training.index_select(0, index);
    const torch::Tensor target = target_all.index_select(0, index);
    const auto [mean, scale] = prior.encode(x);
    const torch::Tensor z = mean + scale * torch::randn_like(scale);
    const torch::Tensor rebuilt = prior.decode_matrices(z);
    const torch::Tensor reconstruction = (rebuilt - target).pow(2).sum({2, 3}).mean();
    const torch::Tensor kl =
        (0.5 * (mean.pow(2) + scale.pow(2) - 1.0) - torch::log(scale + 1e-8)).sum(1).mean();
    const torch::Tensor loss = reconstruction + options.kl_weight * kl;
    optimizer.zero_grad();
    loss.backward();
    optimizer.step();
    smoothed = step == 0 ? loss.item<double>() : 0.98 * smoothed + 0.02 * loss.item<double>();
    if (step % 50 == 0) progress.set_status(fmt::format("loss {:.4f}", smoothed));
    progress.set(step + 1);
  }
  progress.finish();
  prior.set_training(false);
  return prior;
}

PriorEvaluation evaluate_pose_prior(const PosePrior& prior, const torch::Tensor& poses, uint64_t seed) {
  torch::NoGradGuard no_grad;
  PriorEvaluation e;
  e.frames = static_cast<int>(poses.size(0));
  if (e.frames == 0) fail(ErrorCode::kBadValue, kStage, "", "no poses to evaluate");
  const torch::Tensor mean = prior.encode(poses).first;
  const torch::Tensor rebuilt = prior.decode_matrices(mean);
  const torch::Tensor angle = rotation_angle(torch::matmul(rebuilt.transpose(-1, -2), axis_angle_to_matrix(poses)));
  const torch::Tensor per_pose = angle.mean(1) * (180.0 / M_PI);
  e.reconstruction_error_deg = per_pose.mean().item<double>();
  e.reconstruction_p90_deg = std::get<0>(per_pose.sort()).index({static_cast<int64_t>(0.9 * (e.frames - 1))}).item<double>();
  const torch::Tensor real_norm = mean.norm(2, 1);
  e.real_latent_norm = real_norm.mean().item<double>();
  // Uniform random rotations: normalised Gaussian quaternions.
  torch::Generator gen = at::detail::createCPUGenerator(seed);
  const torch::Tensor q = torch::randn({e.frames, prior.num_joints(), 4}, gen, torch::kFloat32);
  const torch::Tensor unit = q / q.norm(2, 2, true) * torch::sign(q.select(2, 0)).unsqueeze(2);
  const torch::Tensor half = torch::acos(unit.select(2, 0).clamp(-1, 1));
  const torch::Tensor axis = unit.slice(2, 1) / torch::sin(half).unsqueeze(2).clamp_min(1e-8);
  const torch::Tensor random_poses = axis * (2.0 * half).unsqueeze(2);
  const torch::Tensor random_norm = prior.encode(random_poses).first.norm(2, 1);
  e.random_latent_norm = random_norm.mean().item<double>();
  const double real_median = std::get<0>(real_norm.sort()).index({e.frames / 2}).item<double>();
  e.random_closer_fraction = (random_norm < real_median).to(torch::kFloat64).mean().item<double>();
  return e;
}

}  // namespace atu::body
