#include "atu/pipeline/tracking_stage.h"

#include <fmt/format.h>

#include "atu/core/atomic_file.h"
#include "atu/core/error.h"
#include "atu/core/log.h"
#include "atu/io/mesh_export.h"
#include "atu/io/npy.h"
#include "atu/pipeline/npz_tensor.h"
#include "atu/render/shade.h"

namespace atu::pipeline {
namespace {

std::vector<int64_t> shape_of(const torch::Tensor& t) { return t.sizes().vec(); }

// The divergence guard's measure (fit/landmark_fit.h) in pixels of the working size; per_frame_px
// -1 where a frame has too few confident landmarks.
nlohmann::json landmark_fit_json(const fit::LandmarkFit& fit, int height) {
  if (!fit.error.defined()) return nullptr;
  std::vector<double> per_frame;
  for (float e : float_values(fit.error)) per_frame.push_back(e < 0 ? -1.0 : e * height);
  return {{"median_px", fit.median * height}, {"p90_px", fit.p90 * height}, {"worst_px", fit.worst * height},
          {"poorly_fit_frames", fit.poor}, {"per_frame_px", per_frame}};
}

}  // namespace

render::Camera conditioning_camera(const MatX3f& normalized_vertices, int width, int height) {
  render::CameraSettings settings;
  settings.width = width;
  settings.height = height;
  return render::make_camera(normalized_vertices, settings);
}

TrackedVideo track_video(const InputMesh& input, const body::BodyModel& model, const LoadedRegistration& registration,
                         const std::vector<Image>& frames, double fps, vision::BlazePose& pose,
                         const body::PosePrior* prior, const TrackingStageOptions& o) {
  const MatX3f& vertices = input.normalized.vertices;
  if (static_cast<Eigen::Index>(registration.binding.face.size()) != vertices.rows()) {
    fail(ErrorCode::kBadValue, "tracking", input.path.string(),
         "the registration's binding holds {} vertices but the mesh has {}: it was registered from another mesh",
         registration.binding.face.size(), vertices.rows());
  }
  if (frames.empty()) fail(ErrorCode::kBadValue, "tracking", "", "the video has no frames");
  TrackedVideo out;
  out.fps = fps;
  out.camera = o.camera ? o.camera->resized(o.width, o.height) : conditioning_camera(vertices, o.width, o.height);
  fit::TrackingObservations obs = fit::make_tracking_observations(frames, fps, out.camera, pose, o.observations, &out.observations);
  // Does frame 0 show this mesh from this camera? IoU of the silhouettes at the silhouette size.
  {
    const int h = static_cast<int>(obs.silhouettes.size(1)), w = static_cast<int>(obs.silhouettes.size(2));
    const Image mask = render::render_mask(vertices, input.normalized.faces, out.camera.resized(w, h));
    double inter = 0, uni = 0;
    const torch::Tensor first = obs.silhouettes[0].contiguous();
    auto s = first.accessor<float, 2>();
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        const bool a = mask.at(x, y)[0] > 0, b = s[y][x] > 0.5f;
        inter += a && b;
        uni += a || b;
      }
    }
    out.first_frame_iou = uni > 0 ? inter / uni : 0.0;
    if (out.first_frame_iou < o.min_first_frame_iou) {
      spdlog::warn("tracking: frame 0 of the video overlaps the mesh's render by IoU {:.2f} (< {:.2f}): the video may show "
                   "another mesh, pose or camera; tracking starts from the registration anyway",
                   out.first_frame_iou, o.min_first_frame_iou);
    }
  }
  if (out.observations.frames_without_person == static_cast<int>(frames.size())) {
    spdlog::warn("tracking: BlazePose found no person in any frame; only the silhouettes guide the fit");
  }
  out.result = fit::track(model, registration.registration, registration.binding, vertices, input.normalized.faces, obs, prior,
                          o.tracker);
  return out;
}

void write_tracking(const std::filesystem::path& dir, const InputMesh& input, const body::BodyModel& model,
                    const TrackedVideo& tracked, bool write_frames) {
  const fit::TrackingResult& r = tracked.result;
  std::filesystem::create_directories(dir);
  io::NpzArchive npz;
  npz["pose"] = io::make_array(shape_of(r.pose), float_values(r.pose));
  npz["global_rotation"] = io::make_array(shape_of(r.global_rotation), float_values(r.global_rotation));
  npz["translation"] = io::make_array(shape_of(r.translation), float_values(r.translation));
  npz["betas"] = io::make_array(shape_of(r.betas), float_values(r.betas));
  npz["scale"] = io::make_array({}, std::vector<double>{r.scale});
  npz["body_joints"] = io::make_array(shape_of(r.body_joints), float_values(r.body_joints));
  npz["mesh_vertices"] = io::make_array(shape_of(r.mesh_vertices), float_values(r.mesh_vertices));
  npz["fps"] = io::make_array({}, std::vector<double>{tracked.fps});
  npz["model"] = io::make_text(model.data().name);
  npz["joint_names"] = io::make_text_lines(model.data().joint_names);
  io::write_npz(dir / "tracking.npz", npz);
  write_view(dir / "view.json", View{tracked.camera, input.normalization});
  if (write_frames) {
    const std::filesystem::path frames = dir / "frames";
    std::filesystem::create_directories(frames);
    for (int t = 0; t < r.frames; ++t) {
      const torch::Tensor v = r.mesh_vertices[t].contiguous();
      const MatX3f normalized = Eigen::Map<const MatX3f>(v.data_ptr<float>(), v.size(0), 3);
      io::write_mesh(frames / fmt::format("frame_{:04d}.ply", t), input.normalization.invert(normalized), input.mesh.faces);
    }
  }
  nlohmann::json log = nlohmann::json::array();
  for (const auto& e : r.log) {
    nlohmann::json terms = nlohmann::json::object();
    for (const auto& [name, value] : e.terms) terms[name] = value;
    log.push_back({{"iteration", e.iteration}, {"total", e.total}, {"terms", terms}});
  }
  nlohmann::json timings = nlohmann::json::object();
  for (const auto& [name, entry] : r.timings.entries()) timings[name] = {{"seconds", entry.seconds}, {"calls", entry.calls}};
  const nlohmann::json report = {{"frames", r.frames},
                                 {"fps", tracked.fps},
                                 {"iterations", r.iterations},
                                 {"refine_iterations", r.refine_iterations},
                                 {"refine_iterations_rejected", r.refine_iterations_rejected},
                                 {"converged", r.converged},
                                 {"resumed_at", r.resumed_at},
                                 {"frames_without_person", tracked.observations.missing},
                                 {"first_frame_iou", tracked.first_frame_iou},
                                 {"landmark_fit", landmark_fit_json(r.landmark_fit, tracked.camera.height)},
                                 {"warmup_landmark_fit", landmark_fit_json(r.warmup_fit, tracked.camera.height)},
                                 {"restarts", r.restarts},
                                 {"refits", r.refits},
                                 {"timings", timings},
                                 {"log", log}};
  write_file_atomic(dir / "tracking.json", report.dump(2) + "\n", "tracking");
}

}  // namespace atu::pipeline
