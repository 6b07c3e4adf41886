// <work dir>/manifest.json: which stages of a work directory are finished, with the digest
// of their inputs (core/digest.h) and the files they wrote. A stage is skipped when its
// recorded digest equals the current one and its outputs still exist; a failed or
// interrupted stage is never recorded, so the next run repeats (or resumes) it. Each stage
// records the build that wrote it ("atu"); a finished stage from another build is still
// skipped (a video model's clip is costly to make again), with a warning naming both builds.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace atu::pipeline {

class StageManifest {
 public:
  // Reads <dir>/manifest.json when it exists; an unreadable one is warned about and ignored.
  // The stages marked done are recorded as written by this build (version and revision).
  explicit StageManifest(std::filesystem::path dir);
  // The same, with `build` in place of this build's name (tests).
  StageManifest(std::filesystem::path dir, std::string build);

  // outputs: relative to the work dir. A stage another build wrote is warned about.
  bool is_done(const std::string& stage, const std::string& digest, const std::vector<std::string>& outputs) const;
  // Records the stage (written atomically at once).
  void mark_done(const std::string& stage, const std::string& digest, const std::vector<std::string>& outputs,
                 double seconds);
  // Forgets the stage and those after it in `order` (for --from).
  void invalidate_from(const std::vector<std::string>& order, const std::string& stage);
  const nlohmann::json& json() const { return json_; }

 private:
  void save() const;
  std::filesystem::path dir_;
  std::string build_;
  nlohmann::json json_;
};

}  // namespace atu::pipeline
