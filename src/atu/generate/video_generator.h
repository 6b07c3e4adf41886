// What every video backend does: given the conditioning render I_0 and the full prompt,
// write a video whose first frame is I_0 (the paper's image-to-video step). The video model
// itself runs outside atu; backends talk to it (or, for `mocap`, stand in for it).
#pragma once

#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "atu/core/image.h"

namespace atu::generate {

struct GenerationRequest {
  Image conditioning;    // I_0, RGB; its size is the video's
  std::string prompt;    // full_prompt(action)
  int num_frames = 150;  // the paper's 5 s at 30 fps
  double fps = 30.0;
  uint64_t seed = 0;
  std::filesystem::path work_dir;  // the backend's own files (inputs it hands on, logs)
};

struct GenerationResult {
  int frames = 0;
  double fps = 0;
  int width = 0, height = 0;
  double first_frame_difference = 0;  // mean |frame 0 - I_0| per channel value (0..255)
  nlohmann::json provenance;          // backend, what it ran or read, its settings
};

class VideoGenerator {
 public:
  virtual ~VideoGenerator() = default;
  virtual std::string name() const = 0;
  // Writes the video atomically. Throws atu::Error naming the backend on failure.
  virtual GenerationResult generate(const GenerationRequest& request, const std::filesystem::path& video_path) = 0;
};

// Frame 0 differs from I_0 by more than this (mean per channel value) → a warning: the
// video model did not keep the conditioning frame, and tracking starts from a mismatch.
constexpr double kFirstFrameWarnDifference = 12.0;

// Reads a video file or a folder of frames made elsewhere, resizes its frames to I_0's size,
// compares frame 0 with I_0 (warning above kFirstFrameWarnDifference) and writes it to
// video_path. max_frames <= 0: all. Throws atu::Error (stage = backend) for a missing
// source, zero frames, or an aspect ratio more than 2% from I_0's.
GenerationResult import_video(const std::filesystem::path& source, const GenerationRequest& request,
                              const std::filesystem::path& video_path, const std::string& backend, int max_frames = 0);

// Backend `video`: a video or frame folder the user made with any video model.
class VideoFileGenerator : public VideoGenerator {
 public:
  explicit VideoFileGenerator(std::filesystem::path source) : source_(std::move(source)) {}
  std::string name() const override { return "video"; }
  GenerationResult generate(const GenerationRequest& request, const std::filesystem::path& video_path) override;

 private:
  std::filesystem::path source_;
};

}  // namespace atu::generate
