// Body model specs, as the CLI takes them: "default" (built in), "makehuman" (the compiled
// model setup or `atu body import-makehuman` left in the data dir), "makehuman:DIR" (the CC0
// asset folder, compiled on first use and cached), "makehuman:FILE.npz", "smpl:FILE.npz"
// (a user's SMPL / SMPL+H / SMPL-X file), or a plain path to a body .npz.
#pragma once

#include <filesystem>
#include <string>

#include "atu/body/body_model_data.h"

namespace atu::body {

// Throws atu::Error naming the spec: unknown kind, missing file, or what the loader rejects.
BodyModelData load_body_model(const std::string& spec);

// Whether a string is a body model spec (not a mesh file): default, makehuman[:...],
// smpl:..., or a path ending in .npz.
bool is_body_model_spec(const std::string& spec);

// Where `makehuman` without a path looks for the compiled model.
std::filesystem::path default_makehuman_model_path();

}  // namespace atu::body
