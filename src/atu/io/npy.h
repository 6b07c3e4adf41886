// NumPy .npy / .npz arrays: the exchange format of the SMPL family (model files, AMASS
// motions), of atu's own parameter and ground-truth files, and of the golden test outputs.
// Written by hand over libzip (no packaged C++ reader handles dtypes, Fortran order and npz).
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <string_view>
#include <vector>

namespace atu::io {

enum class DType { kBool, kInt8, kUInt8, kInt16, kUInt16, kInt32, kUInt32, kInt64, kUInt64, kFloat32, kFloat64, kUnicode };

struct NpyArray {
  std::vector<int64_t> shape;
  DType dtype = DType::kFloat32;
  int item_size = 4;           // bytes per element (characters x 4 for kUnicode)
  bool fortran_order = false;  // as stored; values() always returns C order
  std::string bytes;           // raw little-endian data as stored

  int64_t size() const;  // number of elements
  // Elements converted to T in C (row-major) order. Throws atu::Error (kBadFormat) for
  // text arrays; `source` names the file and key in messages.
  template <typename T>
  std::vector<T> values(const std::string& source = "") const;
  std::string text() const;  // a kUnicode scalar or 1-element array, as UTF-8 (ASCII)
  std::vector<std::string> text_lines() const;  // text() split at newlines (make_text_lines)
  std::string dtype_name() const;  // numpy spelling: "<f4", "<i8", "<U6", ...
};

NpyArray make_array(std::vector<int64_t> shape, const std::vector<float>& data);
NpyArray make_array(std::vector<int64_t> shape, const std::vector<double>& data);
NpyArray make_array(std::vector<int64_t> shape, const std::vector<int32_t>& data);
NpyArray make_array(std::vector<int64_t> shape, const std::vector<int64_t>& data);
NpyArray make_text(const std::string& ascii);
// A list of names (joints, clips) as one text scalar, one per line; names hold no newline.
NpyArray make_text_lines(const std::vector<std::string>& lines);  // a numpy unicode scalar ('<U…', shape ())

// Parses one .npy; source names it in errors. Throws atu::Error (kBadFormat/kUnsupported).
NpyArray parse_npy(std::string_view bytes, const std::string& source);
std::string serialize_npy(const NpyArray& array);

using NpzArchive = std::map<std::string, NpyArray>;  // key without ".npy"

// Throws atu::Error naming the file: kNotFound, kBadFormat (not a zip, corrupt member).
NpzArchive read_npz(const std::filesystem::path& path);
// Deflate-compressed, fixed timestamps (the same arrays give byte-identical files), atomic.
void write_npz(const std::filesystem::path& path, const NpzArchive& arrays);

// The array under key, or an atu::Error (kBadFormat) naming the file and the missing key.
const NpyArray& require(const NpzArchive& archive, const std::string& key, const std::filesystem::path& path);

}  // namespace atu::io
