// Smoothing of skinning weights over the surface. Sharp weight boundaries fold the surface
// when a joint bends (the inside of an elbow or knee); diffusing the weights along the mesh
// widens the transition. A vertex may only take weights of the joints it already had, of
// its dominant joint's parent and of that joint's children, so no weight leaks between
// parts that merely touch (inner thighs, arm against torso).
#pragma once

#include <vector>

#include "atu/core/matrix_types.h"

namespace atu::body {

// weights (V,J) rows summing to 1; parents (J); faces (F,3). Returns (V,J) with at most
// max_influences non-zero weights per row (each >= 1%), rows summing to 1.
MatXf smooth_skinning_weights(const MatXf& weights, const std::vector<int>& parents, const MatX3i& faces,
                              int iterations, int max_influences = 4);

}  // namespace atu::body
