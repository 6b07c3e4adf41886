// Video in and out through FFmpeg (Debian's libavformat/libavcodec/libswscale): mp4 (H.264),
// webm, avi, mov, gif and anything else FFmpeg demuxes; a folder of numbered PNG/JPEG frames
// reads like a video. Frames are RGB8.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "atu/core/image.h"

namespace atu::io {

struct VideoInfo {
  int width = 0;
  int height = 0;
  double fps = 0.0;
  int64_t frame_count = 0;  // from the container; may be an estimate (0: unknown)
  std::string codec;        // "h264", "vp9", "png frames", ...
};

// Reads frames one at a time (a 5 s 768x1280 video is 400 MB as RGB; stages that can,
// stream). Throws atu::Error naming the file: kNotFound, kBadFormat (not a video, no video
// stream, undecodable), kUnsupported (no decoder).
class VideoReader {
 public:
  // folder_fps: frame rate assumed for a folder of images.
  explicit VideoReader(const std::filesystem::path& path, double folder_fps = 30.0);
  ~VideoReader();
  VideoReader(const VideoReader&) = delete;
  VideoReader& operator=(const VideoReader&) = delete;

  const VideoInfo& info() const;
  // Next frame as RGB; false at the end. A stream that breaks off early (truncated file)
  // ends with a warning, not an error, so the frames before the damage are usable.
  bool read(Image& rgb);
  bool truncated() const;  // the stream ended with a decoding error

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct Video {
  std::vector<Image> frames;
  double fps = 0.0;
  bool truncated = false;
};

// Whole video in memory; max_frames < 0 reads all. Throws kBadFormat for zero frames.
Video read_video(const std::filesystem::path& path, int max_frames = -1, double folder_fps = 30.0);

// Encoder chosen from the extension: .mp4/.mov/.mkv H.264 (libx264, yuv420p, CRF),
// .webm VP9, .avi MPEG-4 part 2, .gif GIF. Odd sizes are padded to even for yuv420p
// codecs (by repeating the last row/column). Written to a temporary name, renamed on close().
class VideoWriter {
 public:
  // crf: H.264 quality (0 lossless luma .. 51); 18 is visually lossless.
  VideoWriter(const std::filesystem::path& path, int width, int height, double fps, int crf = 18);
  ~VideoWriter();  // without close(): the partial file is deleted
  VideoWriter(const VideoWriter&) = delete;
  VideoWriter& operator=(const VideoWriter&) = delete;

  void write(const Image& rgb);  // RGB (3 channels), width x height as given
  void close();                  // flushes, writes the trailer, renames into place
  int64_t frames_written() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

bool is_video_path(const std::filesystem::path& path);

// Images in a folder, sorted by the number in their names (frame_2 before frame_10).
std::vector<std::filesystem::path> list_frame_files(const std::filesystem::path& folder);

}  // namespace atu::io
