// What every video backend does: given the conditioning render I_0 and the full prompt,
// write a video whose first frame is I_0 (the paper's image-to-video step). The video model
// itself runs outside atu; backends talk to it (or, for `mocap`, stand in for it).
#pragma once

#include <filesystem>
#include <string>

#include "atu/core/image.h"

namespace atu::generate {

struct GenerationRequest {
  Image conditioning;    // I_0, RGB
  std::string prompt;    // full_prompt(action)
  int num_frames = 150;  // the paper's 5 s at 30 fps
  double fps = 30.0;
};

class VideoGenerator {
 public:
  virtual ~VideoGenerator() = default;
  virtual std::string name() const = 0;
  // Writes the video atomically. Throws atu::Error naming the backend on failure.
  virtual void generate(const GenerationRequest& request, const std::filesystem::path& video_path) = 0;
};

}  // namespace atu::generate
