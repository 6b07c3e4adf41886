#include "atu/io/video_io.h"

#include <gtest/gtest.h>

#include <fstream>

#include "atu/core/atomic_file.h"
#include "atu/core/error.h"
#include "atu/core/testing.h"
#include "atu/io/image_io.h"

namespace atu::io {
namespace {
namespace fs = std::filesystem;

// Frame t: a grey-blue background with a white square that moves right by 4 px per frame.
Image test_frame(int w, int h, int t) {
  Image image(w, h, 3);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      uint8_t* p = image.at(x, y);
      const bool square = x >= 8 + 4 * t && x < 24 + 4 * t && y >= 10 && y < 26;
      p[0] = square ? 250 : 40;
      p[1] = square ? 250 : 90;
      p[2] = square ? 250 : 160;
    }
  }
  return image;
}

double mean_abs_difference(const Image& a, const Image& b) {
  double total = 0;
  for (size_t i = 0; i < a.pixels.size(); ++i) total += std::abs(a.pixels[i] - b.pixels[i]);
  return total / a.pixels.size();
}

void write_test_video(const fs::path& path, int w, int h, int frames, double fps) {
  VideoWriter writer(path, w, h, fps);
  for (int t = 0; t < frames; ++t) writer.write(test_frame(w, h, t));
  writer.close();
}

TEST(VideoIo, Mp4RoundTripKeepsCountSizeRateAndContent) {
  const auto dir = testing::fresh_temp_dir("mp4");
  write_test_video(dir / "v.mp4", 96, 64, 12, 30);
  const Video video = read_video(dir / "v.mp4");
  ASSERT_EQ(video.frames.size(), 12u);
  EXPECT_NEAR(video.fps, 30.0, 1e-6);
  EXPECT_FALSE(video.truncated);
  for (int t = 0; t < 12; ++t) {
    ASSERT_EQ(video.frames[t].width, 96);
    ASSERT_EQ(video.frames[t].height, 64);
    EXPECT_LT(mean_abs_difference(video.frames[t], test_frame(96, 64, t)), 4.0) << "frame " << t;
    // The square is where frame t put it, not where a neighbouring frame did.
    EXPECT_GT(video.frames[t].at(16 + 4 * t, 18)[1], 200);
  }
  VideoReader reader(dir / "v.mp4");
  EXPECT_EQ(reader.info().codec, "h264");
  EXPECT_EQ(reader.info().frame_count, 12);
}

TEST(VideoIo, OtherContainersRoundTrip) {
  const auto dir = testing::fresh_temp_dir("containers");
  for (const char* name : {"v.webm", "v.avi", "v.mov", "v.gif"}) {
    write_test_video(dir / name, 64, 48, 6, 25);
    const Video video = read_video(dir / name);
    ASSERT_EQ(video.frames.size(), 6u) << name;
    EXPECT_EQ(video.frames[0].width, 64) << name;
    EXPECT_EQ(video.frames[0].height, 48) << name;
    EXPECT_NEAR(video.fps, 25.0, 0.5) << name;
    // GIF stores 3-3-2 bit colour; the others are lossy but close.
    const double tolerance = std::string(name) == "v.gif" ? 24.0 : 12.0;
    EXPECT_LT(mean_abs_difference(video.frames[5], test_frame(64, 48, 5)), tolerance) << name;
  }
}

TEST(VideoIo, OddSizesArePaddedToEven) {
  const auto dir = testing::fresh_temp_dir("odd");
  write_test_video(dir / "odd.mp4", 65, 47, 3, 30);
  const Video video = read_video(dir / "odd.mp4");
  ASSERT_EQ(video.frames.size(), 3u);
  EXPECT_EQ(video.frames[0].width, 66);
  EXPECT_EQ(video.frames[0].height, 48);
}

TEST(VideoIo, FolderOfNumberedFramesReadsInNumericOrder) {
  const auto dir = testing::fresh_temp_dir("frames");
  for (int t : {0, 1, 2, 10, 11}) write_image(dir / ("frame_" + std::to_string(t) + ".png"), test_frame(64, 48, t % 8));
  const auto files = list_frame_files(dir);
  ASSERT_EQ(files.size(), 5u);
  EXPECT_EQ(files[3].filename(), "frame_10.png");
  const Video video = read_video(dir, -1, 24.0);
  EXPECT_EQ(video.frames.size(), 5u);
  EXPECT_EQ(video.fps, 24.0);
  EXPECT_EQ(video.frames[4].pixels, test_frame(64, 48, 3).pixels);
}

TEST(VideoIo, SingleFrameVideoWorks) {
  const auto dir = testing::fresh_temp_dir("single");
  write_test_video(dir / "one.mp4", 32, 32, 1, 30);
  EXPECT_EQ(read_video(dir / "one.mp4").frames.size(), 1u);
}

TEST(VideoIo, EmptyGarbageAndTruncatedVideos) {
  const auto dir = testing::fresh_temp_dir("bad_video");
  write_file_atomic(dir / "empty.mp4", "", "test");
  EXPECT_THROW(read_video(dir / "empty.mp4"), Error);
  write_file_atomic(dir / "garbage.mp4", std::string(5000, 'x'), "test");
  EXPECT_THROW(read_video(dir / "garbage.mp4"), Error);
  EXPECT_THROW(read_video(dir / "missing.mp4"), Error);
  fs::create_directories(dir / "no_frames");
  EXPECT_THROW(read_video(dir / "no_frames"), Error);

  // Streams cut part-way: either the frames before the cut come back (fewer than written),
  // or a clear error names the file. Never a crash.
  for (const char* name : {"full.mkv", "full.mp4", "full.webm"}) {
    write_test_video(dir / name, 96, 64, 60, 30);
    const std::string bytes = read_file(dir / name, "test");
    for (double keep : {0.3, 0.6, 0.9}) {
      const fs::path cut = dir / ("cut" + std::to_string(static_cast<int>(keep * 10)) + "_" + name);
      write_file_atomic(cut, bytes.substr(0, static_cast<size_t>(bytes.size() * keep)), "test");
      try {
        const Video v = read_video(cut);
        EXPECT_GT(v.frames.size(), 0u) << cut;
        EXPECT_LT(v.frames.size(), 60u) << cut;
      } catch (const Error& e) {
        EXPECT_EQ(e.code(), ErrorCode::kBadFormat) << e.what();
        EXPECT_NE(std::string(e.what()).find(cut.filename().string()), std::string::npos) << e.what();
      }
    }
  }
}

TEST(VideoIo, WriterWithoutCloseLeavesNothing) {
  const auto dir = testing::fresh_temp_dir("writer_abort");
  {
    VideoWriter writer(dir / "v.mp4", 32, 32, 30);
    writer.write(test_frame(32, 32, 0));
  }
  EXPECT_TRUE(fs::is_empty(dir));
  VideoWriter writer(dir / "w.mp4", 32, 32, 30);
  EXPECT_THROW(writer.write(test_frame(16, 16, 0)), Error);
  EXPECT_THROW(VideoWriter(dir / "x.flv2", 32, 32, 30), Error);
}

}  // namespace
}  // namespace atu::io
