// Backend `command`: an external program makes the video (a diffusers script on the user's
// GPU, a client of a hosted API, ComfyUI's CLI). atu fills a command template, runs it with
// /bin/sh under a timeout, keeps its stdout and stderr in <work_dir>/command.log, and reads
// what it wrote at {out} (a video file or a folder of frames) like the `video` backend.
//
// Placeholders (each substituted shell-quoted): {image} I_0 as PNG, {prompt_file} the full
// prompt as UTF-8 text, {prompt} the prompt itself, {out} where the video must be written
// (<work_dir>/command_out.mp4), {frames}, {fps}, {width}, {height}, {seed}, {work_dir}.
#pragma once

#include <string>

#include "atu/generate/video_generator.h"

namespace atu::generate {

struct CommandOptions {
  std::string command_template;
  double timeout_s = 3600;  // a video model on one GPU takes minutes
};

// The template with its placeholders filled (exposed for tests and --dry-run).
// Throws atu::Error (kBadValue) for an unknown placeholder or a template without {out}.
std::string fill_command_template(const std::string& command_template, const GenerationRequest& request,
                                  const std::filesystem::path& image, const std::filesystem::path& prompt_file,
                                  const std::filesystem::path& out);

class CommandGenerator : public VideoGenerator {
 public:
  explicit CommandGenerator(CommandOptions options);
  std::string name() const override { return "command"; }
  // Throws atu::Error (stage "generate (command)") when the program cannot be run (exit
  // status 126/127), exits non-zero (the log's last lines in the message), exceeds the
  // timeout (its process group is killed), or writes nothing at {out}.
  GenerationResult generate(const GenerationRequest& request, const std::filesystem::path& video_path) override;

 private:
  CommandOptions options_;
};

}  // namespace atu::generate
