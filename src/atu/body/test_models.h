// Small body models for tests: written by the tests themselves (a real SMPL file is
// licence-restricted and not available here).
#pragma once

#include <filesystem>
#include <string>

#include "atu/body/body_model_data.h"

namespace atu::body::testing {

// A chain of `joints` unit boxes along +Y (joint j at y = j), each box skinned to its joint
// with blended weights at the seams, `shapes` random shape directions and, when requested,
// random pose correctives. Deterministic for a given seed.
BodyModelData chain_model(int joints = 4, int shapes = 3, bool pose_correctives = true, unsigned seed = 7);

// Writes m in the official SMPL .npz key layout (v_template, shapedirs, posedirs, J_regressor,
// weights, kintree_table, f). fortran: arrays column-major float64 with int64 faces (the
// chumpy-converted files), otherwise C order float32 with uint32 faces and the root's parent
// as 4294967295. For loader tests: drop a key, plant a NaN, or give v_template a wrong shape.
void write_smpl_npz(const std::filesystem::path& path, const BodyModelData& m, bool fortran, const std::string& drop = "",
                    bool nan = false, bool bad_shape = false);

}  // namespace atu::body::testing
