#include "atu/generate/mocap_reference.h"

#include <algorithm>
#include <cmath>

#include "atu/body/joint_names.h"
#include "atu/body/rotation.h"
#include "atu/core/error.h"
#include "atu/core/log.h"
#include "atu/core/progress.h"
#include "atu/geometry/triangle_mesh.h"
#include "atu/io/image_io.h"
#include "atu/io/npy.h"
#include "atu/io/video_io.h"

namespace atu::generate {
namespace {

constexpr const char* kStage = "generate (mocap)";

MatX3f to_matrix(const torch::Tensor& t) {  // (N,3) float32
  const torch::Tensor c = t.detach().to(torch::kCPU, torch::kFloat32).contiguous();
  return Eigen::Map<const MatX3f>(c.data_ptr<float>(), c.size(0), 3);
}

std::vector<float> floats(const torch::Tensor& t) {
  const torch::Tensor c = t.detach().to(torch::kCPU, torch::kFloat32).contiguous();
  return std::vector<float>(c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
}

io::NpyArray array_of(const torch::Tensor& t) {
  return io::make_array(std::vector<int64_t>(t.sizes().begin(), t.sizes().end()), floats(t));
}

io::NpyArray array_of(const Eigen::Matrix3f& m) {
  std::vector<float> v(9);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) v[r * 3 + c] = m(r, c);
  }
  return io::make_array({3, 3}, v);
}

torch::Tensor rotation_about_y(double angle) {
  const double c = std::cos(angle), s = std::sin(angle);
  return torch::tensor({c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c}, torch::kFloat64).view({3, 3});
}

double smoothstep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3.0 - 2.0 * x);
}

}  // namespace

MocapReference plan_mocap_reference(const body::BodyModel& model, const body::BodyMotion& clip,
                                    const MocapReferenceOptions& options) {
  if (clip.num_frames() < 1) fail(ErrorCode::kBadValue, kStage, clip.source, "the motion has no frames");
  if (clip.pose.size(1) != model.num_joints()) {
    fail(ErrorCode::kBadValue, kStage, clip.source, "the motion is for a model with {} joints, {} has {}",
         clip.pose.size(1), model.data().name, model.num_joints());
  }
  torch::NoGradGuard no_grad;
  const body::BodyModelData& data = model.data();
  MocapReference ref;

  // The view: the rest pose (with the clip's shape) normalised and framed as `atu render`
  // frames any mesh, or the start's.
  const torch::Tensor betas = clip.betas.defined() ? clip.betas.to(torch::kFloat32).view({1, -1}) : model.zero_betas(1);
  const body::BodyOutput rest = model.rest(betas);
  if (options.start) {
    if (!options.start->pose.defined() || options.start->pose.size(0) != model.num_joints()) {
      fail(ErrorCode::kBadValue, kStage, clip.source, "the start pose must have one rotation per joint of {}", data.name);
    }
    ref.normalization = options.start->normalization;
    ref.camera = options.start->camera;
  } else {
    geometry::TriangleMesh rest_mesh;
    rest_mesh.vertices = to_matrix(rest.vertices[0]);
    rest_mesh.faces = data.faces;
    ref.normalization = geometry::compute_normalization(rest_mesh, geometry::UpAxis::kPosY);
    ref.camera = render::make_camera(ref.normalization.apply(rest_mesh.vertices), options.camera);
  }
  const torch::Tensor start_pose = options.start ? options.start->pose.to(torch::kFloat64).view({-1, 3})
                                                 : torch::zeros({model.num_joints(), 3}, torch::kFloat64);
  const torch::Tensor start_rotation = body::axis_angle_to_matrix(start_pose);  // (J,3,3)

  const int F = clip.num_frames();
  const torch::Tensor rest_joints = rest.joints[0].to(torch::kFloat64);  // (J,3)
  const torch::Tensor root_rest = rest_joints[0];
  torch::Tensor R = clip.global_rotation.to(torch::kFloat64).clone();  // (F,3,3)
  torch::Tensor T = clip.translation.to(torch::kFloat64).clone();      // (F,3)
  torch::Tensor pose = clip.pose.to(torch::kFloat64).clone();          // (F,J,3)

  // Face the camera at the start: the heading of the hips' left-right axis at frame 0.
  const body::BodyMotion first = clip.slice(0, 1);
  const torch::Tensor joints0 = model.smpl_joints(body::pose_motion(model, first))[0].to(torch::kFloat64);
  const torch::Tensor left = joints0[body::smpl_joint_index("left_hip")] - joints0[body::smpl_joint_index("right_hip")];
  // forward = left x up = (-left_z, 0, left_x); heading angle about +Y from +Z.
  const double heading = std::atan2(-left[2].item<double>(), left[0].item<double>());
  const torch::Tensor Q = rotation_about_y(-heading);
  R = torch::matmul(Q, R);
  torch::Tensor pelvis = torch::matmul(R, root_rest) + torch::matmul(T, Q.t());  // (F,3) after turning
  // Start over the rest pelvis, then squash drift beyond the limit (normalised units).
  torch::Tensor offset = pelvis.index({torch::indexing::Slice(), torch::indexing::Slice(0, 3, 2)}) -
                         pelvis.index({0, torch::indexing::Slice(0, 3, 2)});
  const double limit = options.max_root_offset / ref.normalization.scale;  // metres
  if (limit > 0) {
    const torch::Tensor norm = offset.norm(2, 1, true).clamp_min(1e-12);
    offset = offset * (limit * torch::tanh(norm / limit) / norm);
  }
  pelvis.select(1, 0).copy_(root_rest[0] + offset.select(1, 0));
  pelvis.select(1, 2).copy_(root_rest[2] + offset.select(1, 1));

  // Blend in from the start pose: joint rotations by slerp from the start's (the identity for
  // the rest pose), the root's from the identity, the pelvis by lerp.
  for (int k = 0; k < F; ++k) {
    const double t = k / clip.fps;
    const double w = options.blend_in_s > 0 ? smoothstep(t / options.blend_in_s) : 1.0;
    if (w >= 1.0) continue;
    const torch::Tensor relative = torch::matmul(start_rotation.transpose(1, 2), body::axis_angle_to_matrix(pose[k]));
    pose[k].copy_(body::matrix_to_axis_angle(
        torch::matmul(start_rotation, body::axis_angle_to_matrix(body::matrix_to_axis_angle(relative) * w))));
    const torch::Tensor root_aa = body::matrix_to_axis_angle(R[k]);
    R[k].copy_(body::axis_angle_to_matrix(root_aa * w));
    pelvis[k].copy_(root_rest + (pelvis[k] - root_rest) * w);
  }
  T = pelvis - torch::matmul(R, root_rest);

  ref.motion = clip;
  ref.motion.pose = pose.to(torch::kFloat32).contiguous();
  body::make_axis_angle_continuous(ref.motion.pose);
  ref.motion.global_rotation = R.to(torch::kFloat32).contiguous();
  ref.motion.translation = T.to(torch::kFloat32).contiguous();
  if (!ref.motion.betas.defined()) ref.motion.betas = torch::zeros({model.num_shapes()});
  return ref;
}

namespace {

// The filmed surface for posed body vertices (Vb,3) in the model frame.
Image render_body(const body::BodyModel& model, const MocapReference& reference, const torch::Tensor& body_vertices,
                  const render::ShadeOptions& shade) {
  const MatX3f normalized = reference.normalization.apply(to_matrix(body_vertices));
  if (reference.surface) {
    return render::render_shaded(reference.surface(normalized), reference.surface_faces, reference.camera, shade);
  }
  return render::render_shaded(normalized, model.data().faces, reference.camera, shade);
}

}  // namespace

Image render_reference_frame(const body::BodyModel& model, const MocapReference& reference, int frame,
                             const render::ShadeOptions& shade) {
  torch::NoGradGuard no_grad;
  const body::BodyOutput out = body::pose_motion(model, reference.motion, frame, frame + 1);
  return render_body(model, reference, out.vertices[0], shade);
}

Image render_conditioning(const body::BodyModel& model, const MocapReference& reference,
                          const render::ShadeOptions& shade) {
  return render_reference_frame(model, reference, 0, shade);
}

void write_mocap_reference(const body::BodyModel& model, const MocapReference& reference,
                           const std::filesystem::path& video_path, const std::filesystem::path& gt_path,
                           const render::ShadeOptions& shade) {
  torch::NoGradGuard no_grad;
  const body::BodyMotion& motion = reference.motion;
  const int F = motion.num_frames();
  const int V = model.num_vertices();
  const render::Camera& camera = reference.camera;
  io::VideoWriter writer(video_path, camera.width, camera.height, motion.fps);
  std::vector<float> vertices, smpl, blaze;
  const bool with_gt = !gt_path.empty();
  if (with_gt) vertices.reserve(static_cast<size_t>(F) * V * 3);
  constexpr int kChunk = 16;
  Progress progress("render reference", F);
  for (int begin = 0; begin < F; begin += kChunk) {
    const int end = std::min(F, begin + kChunk);
    const body::BodyOutput out = body::pose_motion(model, motion, begin, end);
    for (int k = 0; k < end - begin; ++k) {
      writer.write(render_body(model, reference, out.vertices[k], shade));
    }
    if (with_gt) {
      const std::vector<float> v = floats(out.vertices), s = floats(model.smpl_joints(out)),
                               b = floats(model.blazepose_landmarks(out));
      vertices.insert(vertices.end(), v.begin(), v.end());
      smpl.insert(smpl.end(), s.begin(), s.end());
      blaze.insert(blaze.end(), b.begin(), b.end());
    }
    progress.set(end);
  }
  if (with_gt) {
    io::NpzArchive npz;
    npz["vertices"] = io::make_array({F, V, 3}, vertices);
    const MatX3i& faces = model.data().faces;
    npz["faces"] = io::make_array({faces.rows(), 3}, std::vector<int32_t>(faces.data(), faces.data() + faces.size()));
    npz["smpl_joints"] = io::make_array({F, body::kSmplJointCount, 3}, smpl);
    npz["blazepose"] = io::make_array({F, body::kBlazePoseLandmarkCount, 3}, blaze);
    npz["pose"] = array_of(motion.pose);
    npz["global_rotation"] = array_of(motion.global_rotation);
    npz["translation"] = array_of(motion.translation);
    npz["betas"] = array_of(motion.betas);
    npz["normalization_scale"] = io::make_array({}, std::vector<float>{reference.normalization.scale});
    npz["normalization_rotation"] = array_of(reference.normalization.rotation);
    const Eigen::Vector3f& o = reference.normalization.offset;
    npz["normalization_offset"] = io::make_array({3}, std::vector<float>{o.x(), o.y(), o.z()});
    Eigen::Matrix3f K = Eigen::Matrix3f::Identity();
    K(0, 0) = camera.fx;
    K(1, 1) = camera.fy;
    K(0, 2) = camera.cx;
    K(1, 2) = camera.cy;
    npz["camera_K"] = array_of(K);
    npz["cam_from_world_R"] = array_of(camera.cam_from_world_rotation);
    const Eigen::Vector3f& t = camera.cam_from_world_translation;
    npz["cam_from_world_t"] = io::make_array({3}, std::vector<float>{t.x(), t.y(), t.z()});
    npz["image_size"] = io::make_array({2}, std::vector<int32_t>{camera.width, camera.height});
    npz["fps"] = io::make_array({}, std::vector<double>{motion.fps});
    npz["model"] = io::make_text(model.data().name);
    npz["source"] = io::make_text(motion.source);
    npz["joint_names"] = io::make_text_lines(motion.joint_names);
    io::write_npz(gt_path, npz);
  }
  writer.close();
  progress.finish();
}

MocapGenerator::MocapGenerator(const body::BodyModel& model, MocapReference reference, std::filesystem::path gt_path)
    : model_(model), reference_(std::move(reference)), gt_path_(std::move(gt_path)) {}

GenerationResult MocapGenerator::generate(const GenerationRequest& request, const std::filesystem::path& video_path) {
  double difference = 0;
  if (!request.conditioning.empty()) {
    if (reference_.camera.width != request.conditioning.width || reference_.camera.height != request.conditioning.height) {
      fail(ErrorCode::kBadValue, kStage, video_path.string(),
           "the conditioning image is {}x{}, the reference camera renders {}x{}", request.conditioning.width,
           request.conditioning.height, reference_.camera.width, reference_.camera.height);
    }
    difference = io::mean_absolute_difference(render_conditioning(model_, reference_), request.conditioning);
    if (difference > kFirstFrameWarnDifference) {
      spdlog::warn("{}: frame 0 differs from the conditioning image by {:.1f} per channel value", kStage, difference);
    }
  }
  if (request.num_frames > 0 && request.num_frames < reference_.motion.num_frames()) {
    reference_.motion = reference_.motion.slice(0, request.num_frames);
  }
  spdlog::info("mocap backend: {} frames of {} (prompt ignored: the motion is the clip)", reference_.motion.num_frames(),
               reference_.motion.source);
  write_mocap_reference(model_, reference_, video_path, gt_path_);
  GenerationResult result;
  result.frames = reference_.motion.num_frames();
  result.fps = reference_.motion.fps;
  result.width = reference_.camera.width;
  result.height = reference_.camera.height;
  result.first_frame_difference = difference;
  result.provenance = {{"backend", "mocap"},
                       {"note", "reference generator: a stand-in for a video model; the prompt is not used"},
                       {"motion", reference_.motion.source},
                       {"model", model_.data().name},
                       {"carried_surface", static_cast<bool>(reference_.surface)},
                       {"ground_truth", gt_path_.string()}};
  return result;
}

}  // namespace atu::generate
