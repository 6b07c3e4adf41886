// The registration stage of a work directory: landmarks of the input from 16 renders, the
// body fit, the binding, and their files (what `atu register` and `atu animate` write):
//   registration.json  parameters, per-stage loss terms, per-landmark errors, binding counts
//   registration.npz   betas (S), pose (J,3), global_rotation (3,3), translation (3), scale ()
//   binding.npz        face (V) int32, barycentric (V,3), offset (V) float32
//   body.ply           the fitted body in the normalised frame; overlay.png front and side
#pragma once

#include <filesystem>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "atu/body/body_model.h"
#include "atu/body/pose_prior.h"
#include "atu/fit/binding.h"
#include "atu/fit/registration.h"
#include "atu/pipeline/input_mesh.h"
#include "atu/vision/blazepose.h"
#include "atu/vision/multiview_landmarks.h"

namespace atu::pipeline {

struct RegistrationStageOptions {
  fit::RegistrationOptions registration;
  fit::BindingOptions binding;
  vision::MultiViewOptions views;
};

struct RegisteredMesh {
  vision::MultiViewLandmarks landmarks;
  fit::Registration registration;
  fit::Binding binding;
  double binding_error = 0;  // max |rebuilt - input| at t = 0, normalised units
  nlohmann::json report;     // registration.json
};

// Throws atu::Error (kNoResult) for a mesh holding several separate figures, for a mesh
// where BlazePose finds a person in fewer than half the views ("no humanoid found in N of M
// views"), and when the torso is not triangulated.
RegisteredMesh register_input_mesh(const InputMesh& input, const body::BodyModel& model, vision::BlazePose& pose,
                                   const body::PosePrior* prior = nullptr, const RegistrationStageOptions& options = {});

// Writes the files listed above into dir (each atomically).
void write_registration(const std::filesystem::path& dir, const InputMesh& input, const body::BodyModel& model,
                        const RegisteredMesh& registered);

// What the tracker needs back from a registration directory.
struct LoadedRegistration {
  fit::Registration registration;  // parameters and body_vertices/joints (re-posed from the model)
  fit::Binding binding;
};
LoadedRegistration load_registration(const std::filesystem::path& dir, const body::BodyModel& model);

}  // namespace atu::pipeline
