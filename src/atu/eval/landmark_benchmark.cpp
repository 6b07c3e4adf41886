#include "atu/eval/landmark_benchmark.h"

#include <fmt/format.h>

#include "atu/body/body_model.h"
#include "atu/body/joint_names.h"
#include "atu/body/pose_presets.h"
#include "atu/geometry/triangle_mesh.h"
#include "atu/render/shade.h"
#include "atu/vision/landmark_joints.h"
#include "atu/vision/multiview_landmarks.h"

namespace atu::eval {
namespace {

// SMPL joints that BlazePose observes directly (one landmark each).
const int kLimbJoints[] = {1, 2, 4, 5, 7, 8, 16, 17, 18, 19, 20, 21};

struct Posed {
  MatX3f vertices;
  MatX3f smpl_joints;  // (24,3)
};

Posed pose_model(const body::BodyModel& model, const MatX3f& pose) {
  const torch::Tensor p = torch::from_blob(const_cast<float*>(pose.data()), {1, model.num_joints(), 3}).clone();
  const body::BodyOutput out = model.forward(model.zero_betas(1), p);
  const torch::Tensor v = out.vertices[0].contiguous(), j = model.smpl_joints(out)[0].contiguous();
  return {Eigen::Map<const MatX3f>(v.data_ptr<float>(), model.num_vertices(), 3), Eigen::Map<const MatX3f>(j.data_ptr<float>(), 24, 3)};
}

render::Camera framed_camera(const MatX3f& vertices, float azimuth, int width, int height) {
  const Eigen::AlignedBox3f box = geometry::bounding_box(vertices);
  const float distance = render::framing_distance(box, azimuth, 0, 35, width, height);
  return render::orbit_camera(azimuth, 0, distance, 35, width, height, box.center());
}

}  // namespace

DetectionRate detection_rate(const MatX3f& vertices, const MatX3i& faces, vision::BlazePose& pose,
                             const std::vector<float>& azimuths, int width, int height) {
  DetectionRate r;
  render::ShadeOptions shade;
  shade.supersample = 2;
  for (float az : azimuths) {
    const Image img = render::render_shaded(vertices, faces, framed_camera(vertices, az, width, height), shade);
    ++r.frames;
    r.frames_with_person += pose.detect(img).found;
  }
  return r;
}

LandmarkBenchmarkResult benchmark_landmarks(const body::BodyModelData& data, vision::BlazePose& pose,
                                            const LandmarkBenchmarkOptions& options) {
  const body::BodyModel model(data);
  LandmarkBenchmarkResult result;
  result.model = data.name;
  std::vector<MatX3f> poses;
  for (const std::string& name : options.poses) poses.push_back(body::preset_pose(data, name));
  for (const MatX3f& p : options.extra_poses) poses.push_back(p);
  render::ShadeOptions shade;
  shade.supersample = 2;
  double error_sum = 0;
  for (const MatX3f& p : poses) {
    const Posed posed = pose_model(model, p);
    for (float az : options.azimuths) {
      const render::Camera cam = framed_camera(posed.vertices, az, options.width, options.height);
      const Image img = render::render_shaded(posed.vertices, data.faces, cam, shade);
      const vision::PoseResult r = pose.detect(img);
      ++result.frames;
      if (!r.found) continue;
      ++result.frames_with_person;
      // The body's image height: extent of its projected vertices.
      double top = 1e9, bottom = -1e9;
      for (Eigen::Index v = 0; v < posed.vertices.rows(); v += 7) {
        const Eigen::Vector2f px = cam.project(cam.to_camera(posed.vertices.row(v).transpose()));
        top = std::min<double>(top, px.y());
        bottom = std::max<double>(bottom, px.y());
      }
      const double body_height = std::max(1.0, bottom - top);
      const vision::MappedJoints mapped = vision::smpl_joints_from_landmarks(r.landmarks);
      for (int k : kLimbJoints) {
        if (mapped.confidence[k] < 0.5) continue;
        const Eigen::Vector2f gt = cam.project(cam.to_camera(posed.smpl_joints.row(k).transpose()));
        const double e = (mapped.position[k].head<2>() - gt.cast<double>()).norm() / body_height;
        ++result.visible_joints;
        result.joints_within_tolerance += e <= options.joint_tolerance;
        error_sum += e;
      }
    }
  }
  result.mean_joint_error = result.visible_joints ? error_sum / result.visible_joints : 0.0;

  // Triangulation on the rest pose.
  const Posed rest = pose_model(model, body::preset_pose(data, "rest"));
  vision::MultiViewOptions mv;
  mv.views = options.triangulation_views;
  const vision::MultiViewLandmarks tri = vision::triangulate_mesh_landmarks(rest.vertices, data.faces, pose, mv);
  double sum = 0;
  int count = 0;
  for (int k : kLimbJoints) {
    const double e = (tri.joints.position[k] - rest.smpl_joints.row(k).transpose().cast<double>()).norm();
    result.triangulation_errors.emplace_back(body::kSmplJointNames[k], e);
    if (tri.joints.confidence[k] <= 0) continue;
    sum += e;
    ++count;
    result.triangulation_max_error_m = std::max(result.triangulation_max_error_m, e);
  }
  result.triangulation_mean_error_m = count ? sum / count : 0.0;
  return result;
}

nlohmann::json LandmarkBenchmarkResult::to_json() const {
  nlohmann::json errors = nlohmann::json::object();
  for (const auto& [name, e] : triangulation_errors) errors[name] = e;
  return {{"model", model},
          {"frames", frames},
          {"frames_with_person", frames_with_person},
          {"detection_rate", frames ? static_cast<double>(frames_with_person) / frames : 0.0},
          {"visible_limb_joints", visible_joints},
          {"fraction_within_tolerance", visible_joints ? static_cast<double>(joints_within_tolerance) / visible_joints : 0.0},
          {"mean_joint_error_fraction_of_body_height", mean_joint_error},
          {"triangulation_mean_error_m", triangulation_mean_error_m},
          {"triangulation_max_error_m", triangulation_max_error_m},
          {"triangulation_errors_m", errors}};
}

std::string LandmarkBenchmarkResult::summary() const {
  return fmt::format(
      "{}: person found in {}/{} renders ({:.1f}%); {:.1f}% of {} visible limb joints within 5% of the body height "
      "(mean {:.2f}%); triangulated limb joints from 16 views: mean {:.1f} mm, max {:.1f} mm",
      model, frames_with_person, frames, frames ? 100.0 * frames_with_person / frames : 0.0,
      visible_joints ? 100.0 * joints_within_tolerance / visible_joints : 0.0, visible_joints, 100 * mean_joint_error,
      1000 * triangulation_mean_error_m, 1000 * triangulation_max_error_m);
}

}  // namespace atu::eval
