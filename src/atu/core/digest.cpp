#include "atu/core/digest.h"

#include <fmt/format.h>

#include <fstream>
#include <vector>

namespace atu {

void Digest::mix(const void* data, size_t size) {
  const auto* p = static_cast<const unsigned char*>(data);
  uint64_t h = state_;
  for (size_t i = 0; i < size; ++i) {
    h ^= p[i];
    h *= 1099511628211ull;
  }
  state_ = h;
}

Digest& Digest::add(std::string_view bytes) {
  const uint64_t n = bytes.size();
  mix(&n, sizeof n);
  mix(bytes.data(), bytes.size());
  return *this;
}

Digest& Digest::add(double value) { return add(fmt::format("{:.17g}", value)); }

Digest& Digest::add(int64_t value) { return add(std::to_string(value)); }

Digest& Digest::add_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return add("<missing file>" + path.string());
  std::vector<char> buffer(1 << 20);
  uint64_t total = 0;
  while (in) {
    in.read(buffer.data(), static_cast<std::streamsize>(buffer.size()));
    const auto got = static_cast<size_t>(in.gcount());
    mix(buffer.data(), got);
    total += got;
  }
  mix(&total, sizeof total);
  return *this;
}

std::string Digest::hex() const { return fmt::format("{:016x}", state_); }

}  // namespace atu
