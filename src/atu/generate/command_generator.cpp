#include "atu/generate/command_generator.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>

#include "atu/core/atomic_file.h"
#include "atu/core/error.h"
#include "atu/core/log.h"
#include "atu/io/image_io.h"

namespace atu::generate {
namespace {

constexpr const char* kStage = "generate (command)";

std::string shell_quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'') {
      out += "'\\''";
    } else {
      out += c;
    }
  }
  return out + "'";
}

std::string last_lines(const std::filesystem::path& log, int lines) {
  std::ifstream in(log);
  std::vector<std::string> all;
  for (std::string line; std::getline(in, line);) all.push_back(line);
  std::string out;
  for (size_t i = all.size() > static_cast<size_t>(lines) ? all.size() - lines : 0; i < all.size(); ++i) {
    out += "\n  | " + all[i];
  }
  return out;
}

}  // namespace

std::string fill_command_template(const std::string& command_template, const GenerationRequest& request,
                                  const std::filesystem::path& image, const std::filesystem::path& prompt_file,
                                  const std::filesystem::path& out) {
  const std::map<std::string, std::string> values = {
      {"image", image.string()},
      {"prompt_file", prompt_file.string()},
      {"prompt", request.prompt},
      {"out", out.string()},
      {"frames", std::to_string(request.num_frames)},
      {"fps", fmt::format("{:g}", request.fps)},
      {"width", std::to_string(request.conditioning.width)},
      {"height", std::to_string(request.conditioning.height)},
      {"seed", std::to_string(request.seed)},
      {"work_dir", request.work_dir.string()}};
  std::string filled;
  bool has_out = false;
  for (size_t i = 0; i < command_template.size();) {
    if (command_template[i] != '{') {
      filled += command_template[i++];
      continue;
    }
    const size_t close = command_template.find('}', i);
    if (close == std::string::npos) fail(ErrorCode::kBadValue, kStage, "", "unmatched '{{' in --command at {}", i);
    const std::string key = command_template.substr(i + 1, close - i - 1);
    const auto it = values.find(key);
    if (it == values.end()) {
      fail(ErrorCode::kBadValue, kStage, "", "unknown placeholder {{{}}} in --command (known: image, prompt_file, prompt, out, "
           "frames, fps, width, height, seed, work_dir)", key);
    }
    has_out |= key == "out";
    filled += shell_quote(it->second);
    i = close + 1;
  }
  if (!has_out) fail(ErrorCode::kBadValue, kStage, "", "--command must contain {{out}}: where the program writes the video");
  return filled;
}

CommandGenerator::CommandGenerator(CommandOptions options) : options_(std::move(options)) {
  if (options_.command_template.empty()) fail(ErrorCode::kBadValue, kStage, "", "the command backend needs --command");
  if (!(options_.timeout_s > 0)) fail(ErrorCode::kBadValue, kStage, "", "the command timeout must be positive");
}

GenerationResult CommandGenerator::generate(const GenerationRequest& request, const std::filesystem::path& video_path) {
  namespace fs = std::filesystem;
  const fs::path dir = request.work_dir.empty() ? video_path.parent_path() : request.work_dir;
  ensure_directory(dir, kStage);
  const fs::path image = dir / "command_input.png", prompt_file = dir / "command_prompt.txt",
                 out = dir / "command_out.mp4", log = dir / "command.log";
  io::write_image(image, request.conditioning);
  write_file_atomic(prompt_file, request.prompt + "\n", kStage);
  std::error_code ec;
  fs::remove_all(out, ec);  // a previous attempt's output must not pass for this one's
  const std::string command = fill_command_template(options_.command_template, request, image, prompt_file, out);
  spdlog::info("{}: running {}", kStage, command);
  spdlog::info("{}: its output goes to {}", kStage, log.string());

  const int log_fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (log_fd < 0) fail(ErrorCode::kIo, kStage, log.string(), "cannot create the command's log");
  const auto start = std::chrono::steady_clock::now();
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(log_fd);
    fail(ErrorCode::kIo, kStage, "", "fork failed");
  }
  if (pid == 0) {
    ::setpgid(0, 0);  // its own group, so a timeout kills the whole pipeline of processes
    ::dup2(log_fd, STDOUT_FILENO);
    ::dup2(log_fd, STDERR_FILENO);
    const int null_fd = ::open("/dev/null", O_RDONLY);
    if (null_fd >= 0) ::dup2(null_fd, STDIN_FILENO);
    ::execl("/bin/sh", "sh", "-c", command.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  ::close(log_fd);
  ::setpgid(pid, pid);
  int status = 0;
  for (;;) {
    const pid_t done = ::waitpid(pid, &status, WNOHANG);
    if (done == pid) break;
    if (done < 0 && errno != EINTR) fail(ErrorCode::kInternal, kStage, "", "waitpid failed");
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (elapsed > options_.timeout_s) {
      ::kill(-pid, SIGTERM);
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
      ::kill(-pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      fail(ErrorCode::kNoResult, kStage, log.string(), "the command ran past its timeout of {:g} s and was stopped{}",
           options_.timeout_s, last_lines(log, 5));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (WIFSIGNALED(status)) {
    fail(ErrorCode::kNoResult, kStage, log.string(), "the command was killed by signal {}{}", WTERMSIG(status), last_lines(log, 5));
  }
  const int code = WEXITSTATUS(status);
  if (code == 126 || code == 127) {
    fail(ErrorCode::kNotFound, kStage, log.string(), "the command could not be run (exit status {}: not found or not "
         "executable){}", code, last_lines(log, 5));
  }
  if (code != 0) {
    fail(ErrorCode::kNoResult, kStage, log.string(), "the command failed with exit status {}{}", code, last_lines(log, 10));
  }
  if (!fs::exists(out)) {
    fail(ErrorCode::kNoResult, kStage, out.string(), "the command exited successfully but wrote nothing at {{out}}{}",
         last_lines(log, 5));
  }
  GenerationResult result = import_video(out, request, video_path, name(), request.num_frames);
  result.provenance["command"] = command;
  result.provenance["template"] = options_.command_template;
  result.provenance["seconds"] = seconds;
  result.provenance["log"] = log.string();
  return result;
}

}  // namespace atu::generate
