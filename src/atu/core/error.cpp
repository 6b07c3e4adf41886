#include "atu/core/error.h"

namespace atu {
namespace {

std::string compose(const std::string& stage, const std::string& path, const std::string& message) {
  std::string text = stage;
  if (!path.empty()) text += (text.empty() ? "" : ": ") + path;
  if (!message.empty()) text += (text.empty() ? "" : ": ") + message;
  return text;
}

}  // namespace

const char* error_code_name(ErrorCode code) {
  switch (code) {
    case ErrorCode::kNotFound: return "not found";
    case ErrorCode::kBadFormat: return "bad format";
    case ErrorCode::kBadValue: return "bad value";
    case ErrorCode::kUnsupported: return "unsupported";
    case ErrorCode::kIo: return "i/o error";
    case ErrorCode::kNoResult: return "no result";
    case ErrorCode::kInternal: return "internal error";
  }
  return "error";
}

Error::Error(ErrorCode code, std::string stage, std::string path, std::string message)
    : std::runtime_error(compose(stage, path, message)),
      code_(code),
      stage_(std::move(stage)),
      path_(std::move(path)),
      message_(std::move(message)) {}

}  // namespace atu
