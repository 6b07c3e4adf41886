// The motion-capture clips the `mocap` backend can play on a fresh machine: CMU clips that
// Debian's assimp-testmodels package ships as BVH. A prompt picks one by keywords; the list
// is small, so most prompts ("dancing K-pop") fall back to the default clip, which the log
// says. The backend is a stand-in for a video model, not a motion synthesiser.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace atu::generate {

struct BuiltinClip {
  std::string name;         // "walk"
  std::string file;         // under the BVH folder: "01_01.bvh"
  double start_s = 0;       // where the clip's motion is worth filming
  std::vector<std::string> keywords;
  std::string description;
};

const std::vector<BuiltinClip>& builtin_clips();

// The folder of Debian's BVH clips (/usr/share/assimp/models/BVH; ATU_BVH_DIR overrides).
std::filesystem::path builtin_clip_dir();

// By name ("walk"); throws atu::Error (kNotFound) listing the names otherwise.
const BuiltinClip& builtin_clip(const std::string& name);

// The clip whose keywords occur most often in the prompt (whole words, case-insensitive);
// the first clip when none does. reason: one line for the log.
const BuiltinClip& clip_for_prompt(const std::string& prompt, std::string* reason = nullptr);

}  // namespace atu::generate
