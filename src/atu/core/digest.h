// Content digests that decide whether a stage of a work directory is still valid: a stage
// is skipped when the digest of everything it read (files' bytes, options) equals the one
// its last run recorded. FNV-1a 64: not cryptographic, fast, and stable across machines.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

namespace atu {

class Digest {
 public:
  Digest& add(std::string_view bytes);  // also adds the length, so ("ab","c") != ("a","bc")
  Digest& add(double value);
  Digest& add(int64_t value);
  // The file's bytes; a missing file adds a marker (the digest then differs from any file's).
  Digest& add_file(const std::filesystem::path& path);
  std::string hex() const;  // 16 hex digits

 private:
  void mix(const void* data, size_t size);
  uint64_t state_ = 1469598103934665603ull;
};

}  // namespace atu
