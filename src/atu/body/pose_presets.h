// Named poses for exports and renders: the model's rest pose, T-pose and A-pose whatever the
// rest pose is, and a bent pose that exercises elbows, knees, hips and the neck.
#pragma once

#include <string>

#include "atu/body/body_model_data.h"

namespace atu::body {

// (J,3) axis-angle, local to each parent. name: rest, tpose, apose, bent. Throws atu::Error
// (kBadValue) for other names.
MatX3f preset_pose(const BodyModelData& model, const std::string& name);

}  // namespace atu::body
