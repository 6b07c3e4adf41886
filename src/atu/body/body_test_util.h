// Checks shared by the body-model tests: inverted faces under deformation.
#pragma once

#include <torch/torch.h>

#include <string>
#include <vector>

#include "atu/body/body_model.h"

namespace atu::body::testing {

// Faces whose normal, after posing, points against the normal the face would have if it
// moved rigidly with its most-weighted joint: folded-over (inverted) triangles.
// pose (1,J,3), betas (1,S). only_joints: count only faces whose most-weighted joint is one
// of these (empty: all faces).
int count_inverted_faces(const BodyModel& model, const torch::Tensor& pose, const torch::Tensor& betas,
                         const std::vector<int>& only_joints = {});

// A pose (1,J,3) bending both elbows forward, both knees back and the left hip forward by
// `angle` radians (the hip by half), through the model's SMPL joint map.
torch::Tensor bent_limbs(const BodyModel& model, float angle);

// The model joints of the given SMPL joint names (for only_joints).
std::vector<int> model_joints(const BodyModelData& model, const std::vector<std::string>& smpl_names);

}  // namespace atu::body::testing
