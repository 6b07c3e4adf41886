#include "atu/io/mesh_export.h"

#include <fmt/format.h>

#include <cstring>
#include <string>

#include "atu/core/atomic_file.h"
#include "atu/core/error.h"

namespace atu::io {
namespace {

constexpr const char* kStage = "mesh export";

template <typename T>
void append_bytes(std::string& out, const T& value) {
  const size_t at = out.size();
  out.resize(at + sizeof(T));
  std::memcpy(out.data() + at, &value, sizeof(T));
}

std::string ply_bytes(const MatX3f& v, const MatX3i& f, const MatX3f& n) {
  const bool with_normals = n.rows() == v.rows() && n.rows() > 0;
  std::string out = fmt::format(
      "ply\nformat binary_little_endian 1.0\ncomment written by atu\nelement vertex {}\n"
      "property float x\nproperty float y\nproperty float z\n{}element face {}\n"
      "property list uchar int vertex_indices\nend_header\n",
      v.rows(), with_normals ? "property float nx\nproperty float ny\nproperty float nz\n" : "", f.rows());
  out.reserve(out.size() + v.rows() * (with_normals ? 24 : 12) + f.rows() * 13);
  for (Eigen::Index i = 0; i < v.rows(); ++i) {
    for (int k = 0; k < 3; ++k) append_bytes(out, v(i, k));
    if (with_normals) {
      for (int k = 0; k < 3; ++k) append_bytes(out, n(i, k));
    }
  }
  for (Eigen::Index i = 0; i < f.rows(); ++i) {
    append_bytes(out, static_cast<uint8_t>(3));
    for (int k = 0; k < 3; ++k) append_bytes(out, static_cast<int32_t>(f(i, k)));
  }
  return out;
}

std::string obj_bytes(const MatX3f& v, const MatX3i& f, const MatX3f& n) {
  const bool with_normals = n.rows() == v.rows() && n.rows() > 0;
  fmt::memory_buffer out;
  fmt::format_to(std::back_inserter(out), "# written by atu\n");
  for (Eigen::Index i = 0; i < v.rows(); ++i) fmt::format_to(std::back_inserter(out), "v {} {} {}\n", v(i, 0), v(i, 1), v(i, 2));
  if (with_normals) {
    for (Eigen::Index i = 0; i < n.rows(); ++i) fmt::format_to(std::back_inserter(out), "vn {} {} {}\n", n(i, 0), n(i, 1), n(i, 2));
  }
  for (Eigen::Index i = 0; i < f.rows(); ++i) {
    const int a = f(i, 0) + 1, b = f(i, 1) + 1, c = f(i, 2) + 1;
    if (with_normals) {
      fmt::format_to(std::back_inserter(out), "f {0}//{0} {1}//{1} {2}//{2}\n", a, b, c);
    } else {
      fmt::format_to(std::back_inserter(out), "f {} {} {}\n", a, b, c);
    }
  }
  return fmt::to_string(out);
}

}  // namespace

void write_mesh(const std::filesystem::path& path, const MatX3f& vertices, const MatX3i& faces,
                const MatX3f& normals) {
  const std::string ext = path.extension().string();
  for (Eigen::Index i = 0; i < faces.rows(); ++i) {
    for (int k = 0; k < 3; ++k) {
      if (faces(i, k) < 0 || faces(i, k) >= vertices.rows()) {
        fail(ErrorCode::kInternal, kStage, path.string(), "face {} indexes vertex {} of {}", i, faces(i, k), vertices.rows());
      }
    }
  }
  if (!vertices.allFinite()) fail(ErrorCode::kBadValue, kStage, path.string(), "refusing to write non-finite vertices");
  if (ext == ".ply") {
    write_file_atomic(path, ply_bytes(vertices, faces, normals), kStage);
  } else if (ext == ".obj") {
    write_file_atomic(path, obj_bytes(vertices, faces, normals), kStage);
  } else {
    fail(ErrorCode::kUnsupported, kStage, path.string(), "unknown mesh extension '{}' (write .ply or .obj)", ext);
  }
}

}  // namespace atu::io
