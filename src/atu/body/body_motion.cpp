#include "atu/body/body_motion.h"

#include <cmath>

#include "atu/body/joint_names.h"
#include "atu/body/rotation.h"
#include "atu/core/error.h"
#include "atu/io/npy.h"

namespace atu::body {
namespace {

constexpr const char* kStage = "motion read";

std::vector<float> to_floats(const torch::Tensor& t) {
  const torch::Tensor c = t.detach().to(torch::kCPU, torch::kFloat32).contiguous();
  return std::vector<float>(c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
}

io::NpyArray tensor_array(const torch::Tensor& t) {
  return io::make_array(std::vector<int64_t>(t.sizes().begin(), t.sizes().end()), to_floats(t));
}

torch::Tensor read_tensor(const io::NpzArchive& npz, const std::string& key, const std::filesystem::path& path,
                          std::vector<int64_t> expected) {
  const io::NpyArray& a = io::require(npz, key, path);
  if (a.shape.size() != expected.size()) {
    fail(ErrorCode::kBadFormat, kStage, path.string(), "key '{}' has {} dimensions, expected {}", key, a.shape.size(),
         expected.size());
  }
  for (size_t i = 0; i < expected.size(); ++i) {
    if (expected[i] >= 0 && a.shape[i] != expected[i]) {
      fail(ErrorCode::kBadFormat, kStage, path.string(), "key '{}' has size {} in dimension {}, expected {}", key,
           a.shape[i], i, expected[i]);
    }
  }
  std::vector<float> v = a.values<float>(path.string() + ":" + key);
  for (float x : v) {
    if (!std::isfinite(x)) fail(ErrorCode::kBadValue, kStage, path.string(), "key '{}' holds a non-finite value", key);
  }
  return torch::from_blob(v.data(), a.shape, torch::kFloat32).clone();
}

}  // namespace

BodyMotion BodyMotion::slice(int begin, int end) const {
  BodyMotion m = *this;
  m.pose = pose.slice(0, begin, end).clone();
  m.global_rotation = global_rotation.slice(0, begin, end).clone();
  m.translation = translation.slice(0, begin, end).clone();
  return m;
}

BodyOutput pose_motion(const BodyModel& model, const BodyMotion& motion, int begin, int end) {
  if (end < 0) end = motion.num_frames();
  const int64_t n = end - begin;
  const torch::TensorOptions opt = model.options();
  torch::Tensor betas = torch::zeros({n, model.num_shapes()}, opt);
  if (motion.betas.defined() && motion.betas.numel() > 0) {
    const int64_t s = std::min<int64_t>(motion.betas.numel(), model.num_shapes());
    betas.slice(1, 0, s).copy_(motion.betas.slice(0, 0, s).to(opt).unsqueeze(0).expand({n, s}));
  }
  return model.forward(betas, motion.pose.slice(0, begin, end).to(opt), motion.global_rotation.slice(0, begin, end).to(opt),
                       motion.translation.slice(0, begin, end).to(opt));
}

io::NpzArchive motion_npz(const BodyMotion& motion, const BodyModel& model) {
  io::NpzArchive npz;
  npz["pose"] = tensor_array(motion.pose);
  npz["global_rotation"] = tensor_array(motion.global_rotation);
  npz["translation"] = tensor_array(motion.translation);
  npz["betas"] = tensor_array(motion.betas.defined() ? motion.betas : torch::zeros({model.num_shapes()}));
  npz["fps"] = io::make_array({}, std::vector<double>{motion.fps});
  torch::NoGradGuard no_grad;
  std::vector<float> joints;
  joints.reserve(static_cast<size_t>(motion.num_frames()) * kSmplJointCount * 3);
  constexpr int kChunk = 256;  // bounds memory for long clips of dense models
  for (int begin = 0; begin < motion.num_frames(); begin += kChunk) {
    const int end = std::min(motion.num_frames(), begin + kChunk);
    const std::vector<float> part = to_floats(model.smpl_joints(pose_motion(model, motion, begin, end)));
    joints.insert(joints.end(), part.begin(), part.end());
  }
  npz["smpl_joints"] = io::make_array({int64_t{motion.num_frames()}, int64_t{kSmplJointCount}, 3}, joints);
  npz["joint_names"] = io::make_text_lines(motion.joint_names);
  npz["model"] = io::make_text(motion.model);
  npz["source"] = io::make_text(motion.source);
  return npz;
}

void save_motion_npz(const std::filesystem::path& path, const BodyMotion& motion, const BodyModel& model) {
  io::write_npz(path, motion_npz(motion, model));
}

BodyMotion load_motion_npz(const std::filesystem::path& path) {
  const io::NpzArchive npz = io::read_npz(path);
  BodyMotion m;
  m.pose = read_tensor(npz, "pose", path, {-1, -1, 3});
  const int64_t frames = m.pose.size(0);
  if (frames == 0) fail(ErrorCode::kBadValue, kStage, path.string(), "the motion has zero frames");
  m.global_rotation = read_tensor(npz, "global_rotation", path, {frames, 3, 3});
  m.translation = read_tensor(npz, "translation", path, {frames, 3});
  m.betas = read_tensor(npz, "betas", path, {-1});
  const std::vector<double> fps = io::require(npz, "fps", path).values<double>(path.string() + ":fps");
  if (fps.size() != 1 || !(fps[0] > 0.0) || !std::isfinite(fps[0])) {
    fail(ErrorCode::kBadValue, kStage, path.string(), "key 'fps' must be one positive number");
  }
  m.fps = fps[0];
  m.joint_names = io::require(npz, "joint_names", path).text_lines();
  if (static_cast<int64_t>(m.joint_names.size()) != m.pose.size(1)) {
    fail(ErrorCode::kBadFormat, kStage, path.string(), "{} joint names for {} pose joints", m.joint_names.size(),
         m.pose.size(1));
  }
  if (npz.count("model")) m.model = npz.at("model").text();
  if (npz.count("source")) m.source = npz.at("source").text();
  return m;
}

void make_axis_angle_continuous(torch::Tensor& pose) {
  TORCH_CHECK(pose.dim() == 3 && pose.size(2) == 3 && pose.scalar_type() == torch::kFloat32, "pose must be (F,J,3) float32");
  pose = pose.contiguous();
  float* p = pose.data_ptr<float>();
  const int64_t frames = pose.size(0), joints = pose.size(1);
  for (int64_t f = 1; f < frames; ++f) {
    for (int64_t j = 0; j < joints; ++j) {
      const float* prev = p + ((f - 1) * joints + j) * 3;
      float* cur = p + (f * joints + j) * 3;
      const double angle = std::sqrt(double(cur[0]) * cur[0] + double(cur[1]) * cur[1] + double(cur[2]) * cur[2]);
      if (angle < 1e-8) continue;
      const double axis[3] = {cur[0] / angle, cur[1] / angle, cur[2] / angle};
      // The same rotation is (angle + 2 pi k) * axis for any integer k; pick the k nearest prev.
      double best[3] = {cur[0], cur[1], cur[2]};
      double best_d = 1e300;
      for (int k = -2; k <= 2; ++k) {
        const double a = angle + 2.0 * M_PI * k;
        double d = 0.0;
        for (int c = 0; c < 3; ++c) d += (a * axis[c] - prev[c]) * (a * axis[c] - prev[c]);
        if (d < best_d) {
          best_d = d;
          for (int c = 0; c < 3; ++c) best[c] = a * axis[c];
        }
      }
      for (int c = 0; c < 3; ++c) cur[c] = static_cast<float>(best[c]);
    }
  }
}

}  // namespace atu::body
