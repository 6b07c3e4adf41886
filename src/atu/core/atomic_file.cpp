#include "atu/core/atomic_file.h"

#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>

#include "atu/core/error.h"

namespace atu {
namespace fs = std::filesystem;

namespace {

fs::path temp_name_for(const fs::path& final_path) {
  static std::atomic<int> counter{0};
  std::string name = "." + final_path.stem().string() + ".tmp" + std::to_string(getpid()) + "-" +
                     std::to_string(counter++) + final_path.extension().string();
  return final_path.parent_path() / name;
}

}  // namespace

void ensure_directory(const fs::path& dir, const std::string& stage) {
  if (dir.empty()) return;
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec)) {
    fail(ErrorCode::kIo, stage, dir.string(), "exists and is not a folder");
  }
  fs::create_directories(dir, ec);
  if (ec) fail(ErrorCode::kIo, stage, dir.string(), "cannot create folder: {}", ec.message());
}

AtomicOutput::AtomicOutput(fs::path final_path, std::string stage)
    : final_path_(std::move(final_path)), stage_(std::move(stage)) {
  ensure_directory(final_path_.parent_path(), stage_);
  std::error_code ec;
  if (fs::is_directory(final_path_, ec)) {
    fail(ErrorCode::kIo, stage_, final_path_.string(), "is a folder, expected a file path");
  }
  temp_path_ = temp_name_for(final_path_);
}

AtomicOutput::~AtomicOutput() {
  if (!committed_) {
    std::error_code ec;
    fs::remove(temp_path_, ec);
  }
}

void AtomicOutput::commit() {
  std::error_code ec;
  if (!fs::exists(temp_path_, ec)) {
    fail(ErrorCode::kIo, stage_, final_path_.string(), "nothing was written");
  }
  fs::rename(temp_path_, final_path_, ec);
  if (ec) fail(ErrorCode::kIo, stage_, final_path_.string(), "cannot rename into place: {}", ec.message());
  committed_ = true;
}

void write_file_atomic(const fs::path& path, std::string_view bytes, const std::string& stage) {
  AtomicOutput out(path, stage);
  {
    std::FILE* file = std::fopen(out.temp_path().c_str(), "wb");
    if (!file) fail(ErrorCode::kIo, stage, path.string(), "cannot open for writing: {}", std::strerror(errno));
    const size_t written = bytes.empty() ? 0 : std::fwrite(bytes.data(), 1, bytes.size(), file);
    const int flush_failed = std::fflush(file);
    const int close_failed = std::fclose(file);
    if (written != bytes.size() || flush_failed != 0 || close_failed != 0) {
      fail(ErrorCode::kIo, stage, path.string(), "write failed (disk full?): {}", std::strerror(errno));
    }
  }
  out.commit();
}

std::string read_file(const fs::path& path, const std::string& stage) {
  std::error_code ec;
  if (!fs::exists(path, ec)) fail(ErrorCode::kNotFound, stage, path.string(), "no such file");
  if (fs::is_directory(path, ec)) fail(ErrorCode::kBadValue, stage, path.string(), "is a folder, expected a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(ErrorCode::kIo, stage, path.string(), "cannot open for reading");
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) fail(ErrorCode::kIo, stage, path.string(), "read failed");
  return bytes;
}

}  // namespace atu
