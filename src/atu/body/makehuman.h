// The MakeHuman body model, compiled from the CC0 MakeHuman / MPFB2 assets: the body part of
// the base mesh (helper geometry dropped), triangulated; the `cmu_mb` rig (31 bones named
// like CMU's MotionBuilder skeleton) with its skinning weights; joints regressed from the
// surface (MakeHuman places bone heads at helper-cube centres; atu fits vertex weights that
// reproduce them across shapes); and a PCA shape space over samples of the macro model
// (gender, age, muscle, weight, height, proportions, ethnicity blend).
#pragma once

#include <filesystem>

#include "atu/body/body_model_data.h"

namespace atu::body {

struct MakeHumanOptions {
  int samples = 400;           // macro-model samples for the PCA
  int components = 12;         // shape directions kept
  unsigned seed = 1234;
  int weight_smoothing = 150;  // diffusion iterations applied to the rig's skinning weights
};

struct MakeHumanReport {
  double explained_variance = 0;  // fraction of the samples' variance the kept components explain
  double regressor_error_m = 0;   // mean joint error of the regressor on held-out samples (metres)
};

// Throws atu::Error naming the missing or malformed asset file.
BodyModelData import_makehuman(const std::filesystem::path& assets, const MakeHumanOptions& options = {},
                               MakeHumanReport* report = nullptr);

// import_makehuman cached in cache_dir()/models by the assets' path.
BodyModelData makehuman_body_cached(const std::filesystem::path& assets);

}  // namespace atu::body
