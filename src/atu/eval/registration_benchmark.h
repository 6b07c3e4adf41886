// Registration against ground truth (issue "Registration at t=0"): a body model with a random
// shape (within +-1.5 sigma) and a random CMU frame, turned about the vertical, remeshed
// (midpoint subdivision: a different topology), with Gaussian noise, normalised like any
// input; registered from its own renders. Errors are in metres of the ground-truth body.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "atu/body/body_model.h"
#include "atu/body/pose_prior.h"
#include "atu/fit/registration.h"
#include "atu/vision/blazepose.h"

namespace atu::eval {

struct RegistrationBenchmarkOptions {
  int cases = 10;
  uint64_t seed = 1;
  float noise_m = 0.002f;        // per-coordinate sigma
  float max_yaw_deg = 40.0f;
  std::vector<std::filesystem::path> clips;  // CMU frames are drawn from these
  fit::RegistrationOptions registration;
  const body::PosePrior* prior = nullptr;  // registration in the prior's latent when set
};

struct RegistrationCase {
  int clip_frame = 0;
  std::string clip;
  float yaw_deg = 0;
  int views_with_person = 0;
  double joint_error_m = 0;   // mean over the 24 SMPL joints
  double vertex_error_m = 0;  // mean over the body's vertices
  double binding_error = 0;   // max |rebuilt - input| at t = 0, normalised units
};

struct RegistrationBenchmarkResult {
  std::string model;
  std::vector<RegistrationCase> cases;
  double mean_joint_error_m = 0, mean_vertex_error_m = 0;
  std::string summary() const;
};

RegistrationBenchmarkResult benchmark_registration(const body::BodyModel& model, vision::BlazePose& pose,
                                                   const RegistrationBenchmarkOptions& options);

}  // namespace atu::eval
