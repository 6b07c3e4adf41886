// Outputs are written to a temporary name beside the final path and renamed into place only
// when complete, so an interrupted or failed run never leaves a half-written file that a
// later stage (or a resumed run) would mistake for a finished one.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

namespace atu {

class AtomicOutput {
 public:
  // stage names what is being written, for error messages. Creates the parent folder.
  AtomicOutput(std::filesystem::path final_path, std::string stage);
  ~AtomicOutput();  // removes the temporary file unless commit() succeeded
  AtomicOutput(const AtomicOutput&) = delete;
  AtomicOutput& operator=(const AtomicOutput&) = delete;

  // Where to write. Keeps the final extension, so libraries that pick a format from the
  // name (FFmpeg) behave as for the final path.
  const std::filesystem::path& temp_path() const { return temp_path_; }
  const std::filesystem::path& final_path() const { return final_path_; }

  // Renames the temporary file onto the final path; throws atu::Error (kIo) on failure.
  void commit();

 private:
  std::filesystem::path final_path_;
  std::filesystem::path temp_path_;
  std::string stage_;
  bool committed_ = false;
};

// Writes bytes to path atomically; throws atu::Error (kIo) naming the path on failure.
void write_file_atomic(const std::filesystem::path& path, std::string_view bytes,
                       const std::string& stage);

// Reads a whole file; throws atu::Error (kNotFound / kIo).
std::string read_file(const std::filesystem::path& path, const std::string& stage);

// Creates the folder (and parents); a path that exists and is not a folder is an error.
void ensure_directory(const std::filesystem::path& dir, const std::string& stage);

}  // namespace atu
