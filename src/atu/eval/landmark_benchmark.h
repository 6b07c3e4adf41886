// How well BlazePose sees atu's renders, measured against ground truth: renders of a body
// model in several poses and views, BlazePose landmarks mapped to the SMPL joints, compared
// with the model's own SMPL joints projected into the image; and 3D joints triangulated
// from 16 views compared with the model's joints in metres.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "atu/body/body_model_data.h"
#include "atu/vision/blazepose.h"

namespace atu::eval {

struct LandmarkBenchmarkOptions {
  std::vector<std::string> poses = {"rest", "tpose", "apose", "bent"};
  std::vector<MatX3f> extra_poses;         // (J,3) axis-angle poses, e.g. CMU frames
  std::vector<float> azimuths = {0, 30, -30, 60, -60};
  int width = 512, height = 768;
  double joint_tolerance = 0.05;          // fraction of the body's image height
  int triangulation_views = 16;
};

struct LandmarkBenchmarkResult {
  std::string model;
  int frames = 0, frames_with_person = 0;
  int visible_joints = 0, joints_within_tolerance = 0;
  double mean_joint_error = 0;  // fraction of the body's image height, visible joints
  double triangulation_mean_error_m = 0;      // over the 12 limb joints (1:1 with BlazePose)
  double triangulation_max_error_m = 0;
  std::vector<std::pair<std::string, double>> triangulation_errors;  // per SMPL joint, metres
  nlohmann::json to_json() const;
  std::string summary() const;
};

LandmarkBenchmarkResult benchmark_landmarks(const body::BodyModelData& model, vision::BlazePose& pose,
                                            const LandmarkBenchmarkOptions& options = {});

// Detection rate only, for meshes without ground-truth joints (e.g. Debian's human.zae).
struct DetectionRate {
  int frames = 0, frames_with_person = 0;
};
DetectionRate detection_rate(const MatX3f& vertices, const MatX3i& faces, vision::BlazePose& pose,
                             const std::vector<float>& azimuths, int width, int height);

}  // namespace atu::eval
