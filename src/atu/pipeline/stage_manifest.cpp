#include "atu/pipeline/stage_manifest.h"

#include <chrono>
#include <ctime>

#include "atu/core/atomic_file.h"
#include "atu/core/error.h"
#include "atu/core/log.h"
#include "atu/core/version.h"

namespace atu::pipeline {
namespace {

std::string now_utc() {
  const std::time_t t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  char buffer[32];
  std::tm tm{};
  gmtime_r(&t, &tm);
  std::strftime(buffer, sizeof buffer, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buffer;
}

}  // namespace

StageManifest::StageManifest(std::filesystem::path dir)
    : StageManifest(std::move(dir), build_name()) {}

StageManifest::StageManifest(std::filesystem::path dir, std::string build) : dir_(std::move(dir)), build_(std::move(build)) {
  json_ = {{"version", 1}, {"stages", nlohmann::json::object()}};
  const std::filesystem::path path = dir_ / "manifest.json";
  if (!std::filesystem::exists(path)) return;
  try {
    nlohmann::json j = nlohmann::json::parse(read_file(path, "manifest"));
    if (j.value("version", 0) == 1 && j.contains("stages") && j["stages"].is_object()) {
      json_ = std::move(j);
    } else {
      spdlog::warn("{}: not a version 1 manifest; every stage runs again", path.string());
    }
  } catch (const std::exception& e) {
    spdlog::warn("{}: unreadable ({}); every stage runs again", path.string(), e.what());
  }
}

bool StageManifest::is_done(const std::string& stage, const std::string& digest,
                            const std::vector<std::string>& outputs) const {
  const nlohmann::json& stages = json_["stages"];
  if (!stages.contains(stage) || stages[stage].value("digest", "") != digest) return false;
  for (const std::string& output : outputs) {
    if (!std::filesystem::exists(dir_ / output)) return false;
  }
  const std::string written_by = stages[stage].value("atu", "an earlier atu");
  if (written_by != build_) {
    spdlog::warn("stage {}: kept as {} wrote it, though this is {} (--from {} runs it again)", stage, written_by, build_,
                 stage);
  }
  return true;
}

void StageManifest::mark_done(const std::string& stage, const std::string& digest,
                              const std::vector<std::string>& outputs, double seconds) {
  json_["stages"][stage] = {
      {"digest", digest}, {"outputs", outputs}, {"seconds", seconds}, {"finished", now_utc()}, {"atu", build_}};
  save();
}

void StageManifest::invalidate_from(const std::vector<std::string>& order, const std::string& stage) {
  bool after = false;
  for (const std::string& s : order) {
    after |= s == stage;
    if (after) json_["stages"].erase(s);
  }
  if (!after) {
    std::string names;
    for (const std::string& s : order) names += (names.empty() ? "" : ", ") + s;
    fail(ErrorCode::kBadValue, "animate", "", "--from {}: no such stage (stages: {})", stage, names);
  }
  save();
}

void StageManifest::save() const { write_file_atomic(dir_ / "manifest.json", json_.dump(2) + "\n", "manifest"); }

}  // namespace atu::pipeline
