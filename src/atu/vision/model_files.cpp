#include "atu/vision/model_files.h"

#include <cstdlib>

#include "atu/core/error.h"
#include "atu/core/paths.h"

namespace atu::vision {
namespace {

std::filesystem::path existing(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    fail(ErrorCode::kNotFound, "landmarks", path.string(),
         "BlazePose model missing; run ./setup.sh (it installs npm @mediapipe/pose@0.5.1675469404), or set ATU_MODELS_DIR");
  }
  return path;
}

}  // namespace

std::filesystem::path models_dir() {
  if (const char* dir = std::getenv("ATU_MODELS_DIR"); dir && *dir) return dir;
  return data_dir() / "models" / "mediapipe-pose-0.5.1675469404";
}

std::filesystem::path landmark_model_path(const std::string& variant) {
  if (variant != "lite" && variant != "full" && variant != "heavy") {
    fail(ErrorCode::kBadValue, "landmarks", "", "landmark model must be lite, full or heavy (got '{}')", variant);
  }
  return existing(models_dir() / ("pose_landmark_" + variant + ".tflite"));
}

std::filesystem::path detector_model_path() { return existing(models_dir() / "pose_detection.tflite"); }

}  // namespace atu::vision
