#include "atu/pipeline/stage_manifest.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <memory>
#include <sstream>

#include <spdlog/sinks/ostream_sink.h>
#include <spdlog/spdlog.h>

#include "atu/core/atomic_file.h"
#include "atu/core/testing.h"

namespace atu::pipeline {
namespace {

// spdlog's messages while it lives, for the tests that check a warning.
class CapturedLog {
 public:
  CapturedLog() : sink_(std::make_shared<spdlog::sinks::ostream_sink_mt>(text_)) {
    spdlog::default_logger()->sinks().push_back(sink_);
  }
  ~CapturedLog() {
    auto& sinks = spdlog::default_logger()->sinks();
    sinks.erase(std::remove(sinks.begin(), sinks.end(), sink_), sinks.end());
  }
  std::string text() const { return text_.str(); }

 private:
  std::ostringstream text_;
  std::shared_ptr<spdlog::sinks::ostream_sink_mt> sink_;
};

TEST(StageManifest, SkipsAStageOnlyWithItsDigestAndItsOutputs) {
  const auto dir = testing::fresh_temp_dir("stage_manifest_skip");
  write_file_atomic(dir / "a.txt", "a", "test");
  {
    StageManifest manifest(dir, "atu test (1)");
    EXPECT_FALSE(manifest.is_done("video", "d1", {"a.txt"}));
    manifest.mark_done("video", "d1", {"a.txt"}, 2.5);
  }
  StageManifest manifest(dir, "atu test (1)");  // read back from manifest.json
  EXPECT_TRUE(manifest.is_done("video", "d1", {"a.txt"}));
  EXPECT_FALSE(manifest.is_done("video", "d2", {"a.txt"}));
  EXPECT_FALSE(manifest.is_done("video", "d1", {"a.txt", "missing.txt"}));
  EXPECT_EQ(manifest.json()["stages"]["video"]["atu"], "atu test (1)");
  EXPECT_EQ(manifest.json()["stages"]["video"]["seconds"], 2.5);
}

TEST(StageManifest, KeepsAStageAnotherBuildWroteAndSaysSo) {
  const auto dir = testing::fresh_temp_dir("stage_manifest_build");
  write_file_atomic(dir / "a.txt", "a", "test");
  StageManifest(dir, "atu 0.1.0 (old)").mark_done("tracking", "d", {"a.txt"}, 1);
  {
    CapturedLog log;
    EXPECT_TRUE(StageManifest(dir, "atu 0.1.0 (old)").is_done("tracking", "d", {"a.txt"}));
    EXPECT_EQ(log.text().find("kept as"), std::string::npos) << log.text();
  }
  CapturedLog log;
  EXPECT_TRUE(StageManifest(dir, "atu 0.1.0 (new)").is_done("tracking", "d", {"a.txt"}));
  EXPECT_NE(log.text().find("stage tracking: kept as atu 0.1.0 (old) wrote it, though this is atu 0.1.0 (new) "
                            "(--from tracking runs it again)"),
            std::string::npos)
      << log.text();
  // A manifest from before builds were recorded names none.
  nlohmann::json j = nlohmann::json::parse(read_file(dir / "manifest.json", "test"));
  j["stages"]["tracking"].erase("atu");
  write_file_atomic(dir / "manifest.json", j.dump(), "test");
  CapturedLog old_log;
  EXPECT_TRUE(StageManifest(dir, "atu 0.1.0 (new)").is_done("tracking", "d", {"a.txt"}));
  EXPECT_NE(old_log.text().find("kept as an earlier atu wrote it"), std::string::npos) << old_log.text();
}

TEST(StageManifest, TheDefaultBuildNameIsThisVersion) {
  const auto dir = testing::fresh_temp_dir("stage_manifest_version");
  write_file_atomic(dir / "a.txt", "a", "test");
  StageManifest manifest(dir);
  manifest.mark_done("export", "d", {"a.txt"}, 1);
  const std::string build = manifest.json()["stages"]["export"]["atu"];
  EXPECT_EQ(build.rfind("atu ", 0), 0u) << build;
  EXPECT_NE(build.find(" ("), std::string::npos) << build;  // the revision
}

}  // namespace
}  // namespace atu::pipeline
