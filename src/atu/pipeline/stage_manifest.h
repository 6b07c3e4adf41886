// <work dir>/manifest.json: which stages of a work directory are finished, with the digest
// of their inputs (core/digest.h) and the files they wrote. A stage is skipped when its
// recorded digest equals the current one and its outputs still exist; a failed or
// interrupted stage is never recorded, so the next run repeats (or resumes) it.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace atu::pipeline {

class StageManifest {
 public:
  // Reads <dir>/manifest.json when it exists; an unreadable one is warned about and ignored.
  explicit StageManifest(std::filesystem::path dir);

  // outputs: relative to the work dir.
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
  nlohmann::json json_;
};

}  // namespace atu::pipeline
