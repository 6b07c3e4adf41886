#include "atu/generate/video_generator.h"

#include <cmath>

#include "atu/core/error.h"
#include "atu/core/log.h"
#include "atu/io/image_io.h"
#include "atu/io/video_io.h"

namespace atu::generate {

GenerationResult import_video(const std::filesystem::path& source, const GenerationRequest& request,
                              const std::filesystem::path& video_path, const std::string& backend, int max_frames) {
  const std::string stage = "generate (" + backend + ")";
  if (!std::filesystem::exists(source)) fail(ErrorCode::kNotFound, stage, source.string(), "no such video or frame folder");
  io::VideoReader reader(source, request.fps > 0 ? request.fps : 30.0);
  const io::VideoInfo& info = reader.info();
  const int width = request.conditioning.empty() ? info.width : request.conditioning.width;
  const int height = request.conditioning.empty() ? info.height : request.conditioning.height;
  const double aspect = static_cast<double>(info.width) / info.height, wanted = static_cast<double>(width) / height;
  if (std::abs(aspect / wanted - 1.0) > 0.02) {
    fail(ErrorCode::kBadValue, stage, source.string(),
         "the video is {}x{} (aspect {:.3f}) but the conditioning frame is {}x{} ({:.3f}): make the video from "
         "first_frame.png at its aspect ratio", info.width, info.height, aspect, width, height, wanted);
  }
  GenerationResult result;
  result.fps = info.fps > 0 ? info.fps : request.fps;
  result.width = width;
  result.height = height;
  io::VideoWriter writer(video_path, width, height, result.fps);
  Image frame;
  while ((max_frames <= 0 || result.frames < max_frames) && reader.read(frame)) {
    const Image resized = io::resize_image(frame, width, height);
    if (result.frames == 0 && !request.conditioning.empty()) {
      result.first_frame_difference = io::mean_absolute_difference(resized, request.conditioning);
      if (result.first_frame_difference > kFirstFrameWarnDifference) {
        spdlog::warn("{}: frame 0 of {} differs from the conditioning frame by {:.1f} per channel value (> {:.0f}): the "
                     "video model did not keep first_frame.png, tracking may start from a mismatch",
                     stage, source.string(), result.first_frame_difference, kFirstFrameWarnDifference);
      }
    }
    writer.write(resized);
    ++result.frames;
  }
  if (result.frames == 0) fail(ErrorCode::kBadFormat, stage, source.string(), "the video has no frames");
  writer.close();
  result.provenance = {{"backend", backend},
                       {"source", std::filesystem::absolute(source).string()},
                       {"source_size", {info.width, info.height}},
                       {"source_codec", info.codec},
                       {"truncated", reader.truncated()},
                       {"first_frame_difference", result.first_frame_difference}};
  return result;
}

GenerationResult VideoFileGenerator::generate(const GenerationRequest& request, const std::filesystem::path& video_path) {
  return import_video(source_, request, video_path, name(), request.num_frames);
}

}  // namespace atu::generate
