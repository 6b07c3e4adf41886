#include "atu/core/testing.h"

#include <unistd.h>

#include <cstdlib>

namespace atu::testing {
namespace fs = std::filesystem;

fs::path shared_data_dir() {
  if (const char* dir = std::getenv("ATU_SHARED_DATA"); dir && *dir) return dir;
  return ATU_SHARED_DATA_DIR;
}

fs::path assimp_models_dir() { return ATU_ASSIMP_MODELS_DIR; }
fs::path opencv_data_dir() { return ATU_OPENCV_DATA_DIR; }

fs::path fresh_temp_dir(const std::string& name) {
  fs::path root;
  if (const char* dir = std::getenv("ATU_TEST_TMPDIR"); dir && *dir) {
    root = dir;
  } else {
    root = fs::temp_directory_path() / "atu-test";
  }
  const fs::path dir = root / (name + "-" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

}  // namespace atu::testing
