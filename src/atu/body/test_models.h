// Small body models for tests: written by the tests themselves (a real SMPL file is
// licence-restricted and not available here).
#pragma once

#include "atu/body/body_model_data.h"

namespace atu::body::testing {

// A chain of `joints` unit boxes along +Y (joint j at y = j), each box skinned to its joint
// with blended weights at the seams, `shapes` random shape directions and, when requested,
// random pose correctives. Deterministic for a given seed.
BodyModelData chain_model(int joints = 4, int shapes = 3, bool pose_correctives = true, unsigned seed = 7);

}  // namespace atu::body::testing
