// Test helpers: where the real data lives, temporary folders, skipping with a message when
// data that is not on a user's machine (../shared/data) is absent. Linked by tests and
// benchmarks only.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

namespace atu::testing {

std::filesystem::path shared_data_dir();    // ../shared/data (env ATU_SHARED_DATA overrides)
std::filesystem::path assimp_models_dir();  // Debian assimp-testmodels
std::filesystem::path opencv_data_dir();    // Debian opencv-doc example data
// A fresh empty folder for one test, under ATU_TEST_TMPDIR or the system temp dir.
std::filesystem::path fresh_temp_dir(const std::string& name);

}  // namespace atu::testing

// Skips the current test with a clear message when a data file is absent.
#define ATU_REQUIRE_FILE(path_expr)                                                        \
  do {                                                                                     \
    const std::filesystem::path atu_required_path_ = (path_expr);                          \
    if (!std::filesystem::exists(atu_required_path_)) {                                    \
      GTEST_SKIP() << "data not available here: " << atu_required_path_.string()           \
                   << " (../shared/data is only on CI and development machines; Debian "  \
                      "data comes from assimp-testmodels / opencv-doc, see setup.sh)";    \
    }                                                                                      \
  } while (0)
