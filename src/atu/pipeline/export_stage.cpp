#include "atu/pipeline/export_stage.h"

#include <algorithm>
#include <numeric>

#include <fmt/format.h>

#include "atu/body/joint_names.h"
#include "atu/body/retarget.h"
#include "atu/body/rotation.h"
#include "atu/core/atomic_file.h"
#include "atu/core/error.h"
#include "atu/core/log.h"
#include "atu/core/progress.h"
#include "atu/io/bvh.h"
#include "atu/io/gltf_export.h"
#include "atu/io/gltf_playback.h"
#include "atu/io/image_io.h"
#include "atu/io/mesh_export.h"
#include "atu/io/npy.h"
#include "atu/io/video_io.h"
#include "atu/pipeline/npz_tensor.h"
#include "atu/render/shade.h"

namespace atu::pipeline {
namespace {

namespace fs = std::filesystem;
constexpr const char* kStage = "export";

MatX3f to_matrix(const torch::Tensor& t) {  // (N,3)
  const torch::Tensor c = t.detach().to(torch::kCPU, torch::kFloat32).contiguous();
  return Eigen::Map<const MatX3f>(c.data_ptr<float>(), c.size(0), 3);
}

Eigen::Quaternionf quaternion_of(const torch::Tensor& axis_angle) {  // (3)
  const Eigen::Vector3f r(axis_angle[0].item<float>(), axis_angle[1].item<float>(), axis_angle[2].item<float>());
  const float angle = r.norm();
  if (angle < 1e-12f) return Eigen::Quaternionf::Identity();
  return Eigen::Quaternionf(Eigen::AngleAxisf(angle, r / angle));
}

Eigen::Quaternionf quaternion_of_matrix(const torch::Tensor& R) {  // (3,3)
  Eigen::Matrix3f m;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) m(r, c) = R[r][c].item<float>();
  }
  return Eigen::Quaternionf(m).normalized();
}

// Skinning weights of the input mesh: each vertex takes the barycentric blend of its bound
// body face's vertex weights, the 4 largest kept and renormalised (glTF's JOINTS_0/WEIGHTS_0).
void transfer_weights(const fit::Binding& binding, const body::BodyModelData& data, io::SkinnedAnimation& a) {
  const Eigen::Index V = static_cast<Eigen::Index>(binding.face.size());
  const int J = data.num_joints();
  a.joints.resize(V, 4);
  a.weights.resize(V, 4);
  std::vector<float> w(J);
  std::vector<int> order(J);
  for (Eigen::Index v = 0; v < V; ++v) {
    std::fill(w.begin(), w.end(), 0.0f);
    Eigen::Vector3f b = binding.barycentric.row(v).transpose().cwiseMax(0.0f);
    b = b.sum() > 0 ? Eigen::Vector3f(b / b.sum()) : Eigen::Vector3f(1, 0, 0);
    for (int i = 0; i < 3; ++i) {
      const int body_vertex = data.faces(binding.face[v], i);
      for (int j = 0; j < J; ++j) w[j] += b[i] * data.skinning_weights(body_vertex, j);
    }
    std::iota(order.begin(), order.end(), 0);
    std::partial_sort(order.begin(), order.begin() + std::min(4, J), order.end(), [&](int x, int y) { return w[x] > w[y]; });
    float sum = 0;
    for (int i = 0; i < 4; ++i) sum += i < J ? w[order[i]] : 0.0f;
    for (int i = 0; i < 4; ++i) {
      a.joints(v, i) = i < J ? order[i] : 0;
      a.weights(v, i) = i < J && sum > 0 ? w[order[i]] / sum : (i == 0 ? 1.0f : 0.0f);
    }
  }
}

bool has_smpl_skeleton(const body::BodyModelData& data) {
  if (data.num_joints() != body::kSmplJointCount) return false;
  for (int j = 0; j < body::kSmplJointCount; ++j) {
    if (data.joint_names[j] != body::kSmplJointNames[j] || data.parents[j] != body::kSmplParents[j]) return false;
  }
  return true;
}

double file_size_mb(const fs::path& p) { return static_cast<double>(fs::file_size(p)) / (1 << 20); }

}  // namespace

TrackedMotion tracked_motion(const TrackedVideo& tracked) {
  const fit::TrackingResult& r = tracked.result;
  TrackedMotion m;
  m.pose = r.pose.detach().to(torch::kFloat32);
  m.global_rotation = r.global_rotation.detach().to(torch::kFloat32);
  m.translation = r.translation.detach().to(torch::kFloat32);
  m.betas = r.betas.detach().to(torch::kFloat32).view({-1});
  m.scale = r.scale;
  m.fps = tracked.fps;
  m.mesh_vertices = r.mesh_vertices.detach().to(torch::kFloat32);
  m.camera = tracked.camera;
  return m;
}

TrackedMotion load_tracked_motion(const fs::path& dir) {
  const fs::path path = dir / "tracking.npz";
  const io::NpzArchive npz = io::read_npz(path);
  auto get = [&](const std::string& key) { return read_npz_tensor(npz, key, path, kStage); };
  TrackedMotion m;
  m.pose = get("pose");
  m.global_rotation = get("global_rotation");
  m.translation = get("translation");
  m.betas = get("betas").view({-1});
  m.scale = get("scale").item<double>();
  m.fps = get("fps").item<double>();
  m.mesh_vertices = get("mesh_vertices");
  const int64_t T = m.pose.size(0);
  if (m.pose.dim() != 3 || m.global_rotation.size(0) != T || m.translation.size(0) != T || m.mesh_vertices.dim() != 3 ||
      m.mesh_vertices.size(0) != T) {
    fail(ErrorCode::kBadFormat, kStage, path.string(), "pose, global_rotation, translation and mesh_vertices must share "
         "their frame count");
  }
  m.camera = read_view(dir / "view.json").camera;
  return m;
}

body::BodyMotion body_motion_of(const TrackedMotion& motion, const body::BodyModel& model, const std::string& source) {
  body::BodyMotion out;
  out.model = model.data().name;
  out.source = source;
  out.fps = motion.fps;
  out.joint_names = model.data().joint_names;
  out.betas = motion.betas.clone();
  out.pose = motion.pose.clone();
  out.global_rotation = motion.global_rotation.clone();
  out.translation = (motion.translation / motion.scale).contiguous();
  return out;
}

nlohmann::json export_animation(const fs::path& dir, const InputMesh& input, const body::BodyModel& model,
                                const fit::Binding& binding, const TrackedMotion& motion, const fs::path& video,
                                const ExportOptions& options) {
  torch::NoGradGuard no_grad;
  ensure_directory(dir, kStage);
  const int T = motion.frames();
  const Eigen::Index V = input.mesh.vertices.rows();
  if (T < 1) fail(ErrorCode::kBadValue, kStage, dir.string(), "the tracked motion has no frames");
  if (motion.mesh_vertices.size(1) != V) {
    fail(ErrorCode::kBadValue, kStage, dir.string(), "the tracked meshes have {} vertices, the input {}",
         motion.mesh_vertices.size(1), V);
  }
  nlohmann::json report = {{"frames", T}, {"fps", motion.fps}, {"vertices", V}};
  nlohmann::json files = nlohmann::json::object();
  const double height = (input.mesh.vertices.colwise().maxCoeff() - input.mesh.vertices.colwise().minCoeff()).maxCoeff();

  // Meshes in the input file's frame.
  std::vector<MatX3f> frames(T);
  for (int k = 0; k < T; ++k) frames[k] = input.normalization.invert(to_matrix(motion.mesh_vertices[k]));

  {
    io::MorphAnimation morph;
    morph.name = input.path.stem().string();
    morph.faces = input.mesh.faces;
    morph.frames = frames;
    morph.fps = motion.fps;
    const fs::path path = dir / "animation.glb";
    io::write_morph_animation_glb(path, morph);
    // Read it back as a viewer plays it: frame k must be the tracked mesh k.
    const io::GltfPlayback playback(path);
    double worst = 0;
    for (int k = 0; k < T; k += std::max(1, T / 10)) worst = std::max<double>(worst, (playback.positions(k) - frames[k]).cwiseAbs().maxCoeff());
    files["animation.glb"] = {{"megabytes", file_size_mb(path)}, {"morph_targets", T}, {"playback_error", worst / height}};
  }

  if (options.skinned) {
    const body::BodyModelData& data = model.data();
    io::SkinnedAnimation a;
    a.name = input.path.stem().string();
    a.vertices = frames[0];
    a.faces = input.mesh.faces;
    a.joint_names = data.joint_names;
    a.parents = data.parents;
    transfer_weights(binding, data, a);
    const MatX3f rest = to_matrix(model.rest(motion.betas.view({1, -1})).joints[0]);
    a.joint_offsets.resize(rest.rows(), 3);
    for (Eigen::Index j = 0; j < rest.rows(); ++j) {
      a.joint_offsets.row(j) = rest.row(j);
      if (data.parents[j] >= 0) a.joint_offsets.row(j) -= rest.row(data.parents[j]);
    }
    // scene (file) from world (normalised): the inverse of normalised = s R x + o.
    const geometry::Normalization& n = input.normalization;
    a.scene_from_world.setIdentity();
    a.scene_from_world.topLeftCorner<3, 3>() = n.rotation.transpose() / n.scale;
    a.scene_from_world.topRightCorner<3, 1>() = -n.rotation.transpose() * n.offset / n.scale;
    a.root_scale = static_cast<float>(motion.scale);
    a.fps = motion.fps;
    for (int k = 0; k < T; ++k) {
      a.root_translation.emplace_back(motion.translation[k][0].item<float>(), motion.translation[k][1].item<float>(),
                                      motion.translation[k][2].item<float>());
      a.root_rotation.push_back(quaternion_of_matrix(motion.global_rotation[k]));
      std::vector<Eigen::Quaternionf> joints(data.num_joints());
      for (int j = 0; j < data.num_joints(); ++j) joints[j] = quaternion_of(motion.pose[k][j]);
      a.joint_rotation.push_back(joints);
    }
    const fs::path path = dir / "animation_skinned.glb";
    io::write_skinned_animation_glb(path, a);
    double sum = 0, worst = 0;
    int n_frames = 0;
    for (int k = 0; k < T; k += std::max(1, T / 10), ++n_frames) {
      const Eigen::VectorXf d = (io::skinned_positions(a, k) - frames[k]).rowwise().norm();
      sum += d.mean();
      worst = std::max<double>(worst, d.maxCoeff());
    }
    files["animation_skinned.glb"] = {{"megabytes", file_size_mb(path)},
                                      {"joints", data.num_joints()},
                                      {"skinning_error_mean", sum / n_frames / height},
                                      {"skinning_error_max", worst / height}};
  }

  {
    const body::BodyMotion body_motion = body_motion_of(motion, model, "atu tracking of " + input.path.filename().string());
    const fs::path npz_path = dir / "motion.npz";
    io::NpzArchive npz = body::motion_npz(body_motion, model);
    if (has_smpl_skeleton(model.data())) {
      // AMASS: the root orientation turns about the pelvis, trans places it:
      //   R_t (Rot(theta_0)(x - j0) + j0) + T_t/s = R_root (x - j0) + j0 + trans.
      const torch::Tensor j0 = model.rest(motion.betas.view({1, -1})).joints[0][0];  // (3)
      const torch::Tensor root =
          torch::matmul(body_motion.global_rotation, body::axis_angle_to_matrix(body_motion.pose.select(1, 0)));
      torch::Tensor poses = body_motion.pose.clone();
      poses.select(1, 0).copy_(body::matrix_to_axis_angle(root));
      body::make_axis_angle_continuous(poses);
      const torch::Tensor trans = torch::matmul(body_motion.global_rotation, j0) + body_motion.translation - j0;
      npz["poses"] = io::make_array({T, 3 * model.num_joints()}, float_values(poses));
      npz["trans"] = io::make_array({T, 3}, float_values(trans));
      npz["mocap_framerate"] = io::make_array({}, std::vector<double>{motion.fps});
      npz["gender"] = io::make_text("neutral");
    }
    io::write_npz(npz_path, npz);
    files["motion.npz"] = {{"amass_keys", has_smpl_skeleton(model.data())}};
    io::write_bvh(dir / "motion.bvh", body::motion_to_bvh(body_motion, model.data()));
    files["motion.bvh"] = nlohmann::json::object();
  }

  if (options.frames) {
    const fs::path frames_dir = dir / "frames";
    fs::create_directories(frames_dir);
    for (int k = 0; k < T; ++k) io::write_mesh(frames_dir / fmt::format("frame_{:04d}.ply", k), frames[k], input.mesh.faces);
    files["frames"] = {{"count", T}};
  }

  if (options.preview) {
    const render::Camera& front = motion.camera;
    render::CameraSettings side_settings;
    side_settings.width = front.width;
    side_settings.height = front.height;
    side_settings.azimuth_deg = 90;
    const MatX3f first = to_matrix(motion.mesh_vertices[0]);
    const render::Camera side = render::make_camera(first, side_settings);
    const int w = front.width, h = front.height;
    io::VideoReader reader(video, motion.fps);
    const fs::path path = dir / "preview.mp4";
    io::VideoWriter writer(path, 3 * w, h, motion.fps);
    Progress progress("preview", T);
    Image frame;
    for (int k = 0; k < T; ++k) {
      Image panel(3 * w, h, 3, 255);
      const Image left = reader.read(frame) ? io::resize_image(frame, w, h) : Image(w, h, 3, 255);
      const MatX3f vertices = to_matrix(motion.mesh_vertices[k]);
      const Image middle = render::render_shaded(vertices, input.normalized.faces, front);
      const Image right = render::render_shaded(vertices, input.normalized.faces, side);
      const Image* parts[3] = {&left, &middle, &right};
      for (int p = 0; p < 3; ++p) {
        for (int y = 0; y < h; ++y) std::copy_n(parts[p]->at(0, y), 3 * w, panel.at(p * w, y));
      }
      writer.write(panel);
      progress.set(k + 1);
    }
    writer.close();
    progress.finish();
    files["preview.mp4"] = {{"megabytes", file_size_mb(path)}, {"size", {3 * w, h}}};
  }
  report["files"] = files;
  return report;
}

}  // namespace atu::pipeline
