// The `video` and `command` backends: resizing, the first-frame check, the external
// program's failures.
#include <gtest/gtest.h>

#include "atu/core/atomic_file.h"
#include "atu/core/error.h"
#include "atu/core/testing.h"
#include "atu/generate/builtin_clips.h"
#include "atu/generate/command_generator.h"
#include "atu/generate/video_generator.h"
#include "atu/io/image_io.h"
#include "atu/io/video_io.h"

namespace atu::generate {
namespace {
namespace fs = std::filesystem;

// A grey figure-like block on white that moves right by `shift` pixels.
Image frame(int w, int h, int shift) {
  Image img(w, h, 3, 255);
  for (int y = h / 4; y < 3 * h / 4; ++y) {
    for (int x = w / 3 + shift; x < 2 * w / 3 + shift && x < w; ++x) {
      for (int c = 0; c < 3; ++c) img.at(x, y)[c] = 120;
    }
  }
  return img;
}

GenerationRequest request(const fs::path& dir) {
  GenerationRequest r;
  r.conditioning = frame(48, 80, 0);
  r.prompt = "doing the robot, don't stop";
  r.num_frames = 0;
  r.fps = 30;
  r.work_dir = dir;
  return r;
}

ErrorCode error_of(const std::function<void()>& f, const std::string& contains = "") {
  try {
    f();
  } catch (const Error& e) {
    if (!contains.empty()) {
      EXPECT_NE(std::string(e.what()).find(contains), std::string::npos) << e.what();
    }
    return e.code();
  }
  ADD_FAILURE() << "expected an error";
  return ErrorCode::kInternal;
}

TEST(VideoFileGenerator, ResizesToTheConditioningSizeAndChecksFrameZero) {
  const fs::path dir = testing::fresh_temp_dir("video_backend");
  {
    io::VideoWriter writer(dir / "user.mp4", 96, 160, 24);  // twice the size, another rate
    for (int k = 0; k < 6; ++k) writer.write(frame(96, 160, 4 * k));
    writer.close();
  }
  VideoFileGenerator backend(dir / "user.mp4");
  const GenerationResult r = backend.generate(request(dir), dir / "video.mp4");
  EXPECT_EQ(r.frames, 6);
  EXPECT_NEAR(r.fps, 24, 1e-6);
  EXPECT_EQ(r.width, 48);
  EXPECT_EQ(r.height, 80);
  EXPECT_LT(r.first_frame_difference, 5.0);
  const io::Video video = io::read_video(dir / "video.mp4");
  ASSERT_EQ(video.frames.size(), 6u);
  EXPECT_EQ(video.frames[0].width, 48);
  EXPECT_EQ(r.provenance["backend"], "video");

  // A video that does not start from I_0 is taken with its difference measured.
  GenerationRequest other = request(dir);
  other.conditioning = Image(48, 80, 3, 255);
  const GenerationResult shifted = backend.generate(other, dir / "video2.mp4");
  EXPECT_GT(shifted.first_frame_difference, kFirstFrameWarnDifference);
}

TEST(VideoFileGenerator, RefusesOtherAspectRatiosEmptyFoldersAndMissingFiles) {
  const fs::path dir = testing::fresh_temp_dir("video_backend_bad");
  {
    io::VideoWriter writer(dir / "wide.mp4", 160, 96, 30);
    writer.write(frame(160, 96, 0));
    writer.close();
  }
  EXPECT_EQ(error_of([&] { VideoFileGenerator(dir / "wide.mp4").generate(request(dir), dir / "v.mp4"); }, "aspect"),
            ErrorCode::kBadValue);
  fs::create_directories(dir / "empty");
  EXPECT_NE(error_of([&] { VideoFileGenerator(dir / "empty").generate(request(dir), dir / "v.mp4"); }), ErrorCode::kInternal);
  EXPECT_EQ(error_of([&] { VideoFileGenerator(dir / "missing.mp4").generate(request(dir), dir / "v.mp4"); }),
            ErrorCode::kNotFound);
  EXPECT_FALSE(fs::exists(dir / "v.mp4"));
}

TEST(CommandGenerator, FillsTheTemplateShellQuoted) {
  GenerationRequest r = request("/work dir");
  r.num_frames = 150;
  const std::string filled = fill_command_template("gen --image {image} --prompt {prompt} --out {out} --frames {frames}", r,
                                                   "/a b/i.png", "/p.txt", "/o.mp4");
  EXPECT_EQ(filled, "gen --image '/a b/i.png' --prompt 'doing the robot, don'\\''t stop' --out '/o.mp4' --frames '150'");
  EXPECT_EQ(error_of([&] { fill_command_template("gen {nope} {out}", r, "i", "p", "o"); }, "nope"), ErrorCode::kBadValue);
  EXPECT_EQ(error_of([&] { fill_command_template("gen {image}", r, "i", "p", "o"); }, "{out}"), ErrorCode::kBadValue);
}

TEST(CommandGenerator, RunsAProgramThatWritesFrames) {
  const fs::path dir = testing::fresh_temp_dir("command_backend");
  // Stands in for a video model: three copies of I_0 as a frame folder, and the prompt it got.
  CommandGenerator backend({"mkdir -p {out} && for k in 0 1 2; do cp {image} {out}/frame_$k.png; done && "
                            "cp {prompt_file} {work_dir}/seen_prompt.txt && echo made {frames} frames",
                            30});
  const GenerationResult r = backend.generate(request(dir), dir / "video.mp4");
  EXPECT_EQ(r.frames, 3);
  EXPECT_LT(r.first_frame_difference, 1.0);
  EXPECT_EQ(read_file(dir / "seen_prompt.txt", "test"), "doing the robot, don't stop\n");
  EXPECT_NE(read_file(dir / "command.log", "test").find("made 0 frames"), std::string::npos);
  EXPECT_EQ(io::read_video(dir / "video.mp4").frames.size(), 3u);
}

TEST(CommandGenerator, ReportsUnreachableFailingSilentAndSlowCommands) {
  const fs::path dir = testing::fresh_temp_dir("command_backend_bad");
  const GenerationRequest r = request(dir);
  auto run = [&](const std::string& command, double timeout = 30) {
    CommandGenerator({command, timeout}).generate(r, dir / "video.mp4");
  };
  EXPECT_EQ(error_of([&] { run("atu-no-such-video-model --out {out}"); }, "could not be run"), ErrorCode::kNotFound);
  EXPECT_EQ(error_of([&] { run("echo the GPU is busy >&2; exit 3 # {out}"); }, "the GPU is busy"), ErrorCode::kNoResult);
  EXPECT_EQ(error_of([&] { run("true {out}"); }, "wrote nothing"), ErrorCode::kNoResult);
  EXPECT_EQ(error_of([&] { run("sleep 20 # {out}", 0.3); }, "timeout"), ErrorCode::kNoResult);
  EXPECT_EQ(error_of([&] { run("echo not a video > {out}"); }), ErrorCode::kBadFormat);
  EXPECT_FALSE(fs::exists(dir / "video.mp4"));
}

TEST(BuiltinClips, PromptKeywordsPickAClipAndEveryClipIsOnDisk) {
  std::string reason;
  EXPECT_EQ(clip_for_prompt("Shadow-boxing: jabs and a KICK", &reason).name, "boxing");
  EXPECT_NE(reason.find("jabs"), std::string::npos);
  EXPECT_EQ(clip_for_prompt("jumping over a puddle").name, "jump");
  EXPECT_EQ(clip_for_prompt("dancing K-pop", &reason).name, "walk");
  EXPECT_NE(reason.find("no built-in clip matches"), std::string::npos);
  EXPECT_EQ(builtin_clip("boxing").file, "Boxing_Toes.bvh");
  EXPECT_EQ(error_of([] { builtin_clip("salsa"); }, "walk, jump, boxing"), ErrorCode::kNotFound);
  for (const BuiltinClip& c : builtin_clips()) {
    const fs::path path = testing::assimp_models_dir() / "BVH" / c.file;
    ATU_REQUIRE_FILE(path);
  }
}

}  // namespace
}  // namespace atu::generate
