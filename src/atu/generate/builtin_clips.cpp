#include "atu/generate/builtin_clips.h"

#include <cctype>
#include <cstdlib>

#include <fmt/format.h>

#include "atu/core/error.h"

namespace atu::generate {

const std::vector<BuiltinClip>& builtin_clips() {
  static const std::vector<BuiltinClip> clips = {
      {"walk", "01_01.bvh", 1.0,
       {"walk", "walking", "walks", "stroll", "strolling", "step", "steps", "stepping", "climb", "climbing", "explore",
        "playground", "obstacle", "obstacles", "wander", "move", "moving"},
       "CMU 01_01: playground, climbing and stepping over obstacles"},
      {"jump", "01_03.bvh", 2.0,
       {"jump", "jumping", "jumps", "hop", "hopping", "leap", "leaping", "sit", "sitting", "stand", "standing", "stool"},
       "CMU 01_03: playground, stepping up, jumping down, sitting"},
      {"boxing", "Boxing_Toes.bvh", 1.0,
       {"box", "boxing", "boxer", "punch", "punching", "punches", "fight", "fighting", "jab", "jabs", "kick", "kicking",
        "martial", "karate", "kung", "spar", "sparring", "shadowbox", "shadowboxing"},
       "boxing on the toes, punches and guard"},
  };
  return clips;
}

std::filesystem::path builtin_clip_dir() {
  const char* env = std::getenv("ATU_BVH_DIR");
  return env && *env ? std::filesystem::path(env) : std::filesystem::path("/usr/share/assimp/models/BVH");
}

const BuiltinClip& builtin_clip(const std::string& name) {
  std::string names;
  for (const BuiltinClip& c : builtin_clips()) {
    if (c.name == name) return c;
    names += (names.empty() ? "" : ", ") + c.name;
  }
  fail(ErrorCode::kNotFound, "generate (mocap)", "", "no built-in clip '{}' (built-in: {}; or give a .bvh file)", name, names);
}

const BuiltinClip& clip_for_prompt(const std::string& prompt, std::string* reason) {
  std::vector<std::string> words;
  std::string word;
  for (char ch : prompt + " ") {
    if (std::isalpha(static_cast<unsigned char>(ch))) {
      word += static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    } else if (!word.empty()) {
      words.push_back(word);
      word.clear();
    }
  }
  const BuiltinClip* best = &builtin_clips().front();
  int best_hits = 0;
  std::string matched;
  for (const BuiltinClip& c : builtin_clips()) {
    int hits = 0;
    std::string seen;
    for (const std::string& w : words) {
      for (const std::string& k : c.keywords) {
        if (w == k) {
          ++hits;
          seen += (seen.empty() ? "" : ", ") + w;
        }
      }
    }
    if (hits > best_hits) {
      best = &c;
      best_hits = hits;
      matched = seen;
    }
  }
  if (reason) {
    *reason = best_hits > 0 ? fmt::format("built-in clip '{}' ({}) for the prompt's words: {}", best->name, best->description, matched)
                            : fmt::format("no built-in clip matches the prompt; playing '{}' ({}). The mocap backend "
                                          "stands in for a video model: use --backend video or command for the prompt's "
                                          "motion", best->name, best->description);
  }
  return *best;
}

}  // namespace atu::generate
