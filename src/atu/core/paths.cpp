#include "atu/core/paths.h"

#include <cstdlib>

namespace atu {
namespace {

std::filesystem::path from_env(const char* own, const char* xdg, const char* fallback) {
  if (const char* dir = std::getenv(own); dir && *dir) return dir;
  if (const char* dir = std::getenv(xdg); dir && *dir) return std::filesystem::path(dir) / "atu";
  const char* home = std::getenv("HOME");
  return std::filesystem::path(home && *home ? home : "/tmp") / fallback / "atu";
}

}  // namespace

std::filesystem::path data_dir() { return from_env("ATU_DATA_DIR", "XDG_DATA_HOME", ".local/share"); }
std::filesystem::path cache_dir() { return from_env("ATU_CACHE_DIR", "XDG_CACHE_HOME", ".cache"); }

}  // namespace atu
