// Where the BlazePose model files are: setup.sh installs npm @mediapipe/pose into
// data_dir()/models/mediapipe-pose-0.5.1675469404 (the detector renamed to its upstream
// name, pose_detection.tflite). ATU_MODELS_DIR overrides the folder.
#pragma once

#include <filesystem>
#include <string>

namespace atu::vision {

std::filesystem::path models_dir();

// "lite", "full" or "heavy" -> the landmark model's path; throws atu::Error (kBadValue) for
// other names and (kNotFound) with the install command when the file is missing.
std::filesystem::path landmark_model_path(const std::string& variant);
std::filesystem::path detector_model_path();

}  // namespace atu::vision
