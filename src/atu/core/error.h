// Typed errors with context. Every failure a user can cause (bad file, bad value, missing
// model) is reported as an atu::Error that names the stage, the file and what was expected,
// so the CLI can print one line and exit non-zero instead of crashing.
#pragma once

#include <fmt/format.h>

#include <stdexcept>
#include <string>
#include <string_view>

namespace atu {

enum class ErrorCode {
  kNotFound,     // a file, model or key that should exist does not
  kBadFormat,    // a file exists but its content is not what its type promises
  kBadValue,     // a value is out of range, NaN, inconsistent with another
  kUnsupported,  // valid input that atu does not handle (an op, a codec, a layout)
  kIo,           // the operating system refused (permissions, disk full)
  kNoResult,     // the computation ran but found nothing (no person, no faces)
  kInternal,     // a bug: an invariant atu itself should have kept
};

const char* error_code_name(ErrorCode code);

class Error : public std::runtime_error {
 public:
  // stage: what atu was doing ("mesh import", "video read"); path: the file involved or "".
  Error(ErrorCode code, std::string stage, std::string path, std::string message);

  ErrorCode code() const { return code_; }
  const std::string& stage() const { return stage_; }
  const std::string& path() const { return path_; }
  const std::string& message() const { return message_; }

 private:
  ErrorCode code_;
  std::string stage_;
  std::string path_;
  std::string message_;
};

template <typename... Args>
[[noreturn]] void fail(ErrorCode code, std::string_view stage, std::string_view path,
                       fmt::format_string<Args...> format, Args&&... args) {
  throw Error(code, std::string(stage), std::string(path),
              fmt::format(format, std::forward<Args>(args)...));
}

}  // namespace atu
