#include "atu/io/npy.h"

#include <zip.h>

#include <algorithm>
#include <cstring>
#include <memory>
#include <numeric>
#include <sstream>

#include "atu/core/atomic_file.h"
#include "atu/core/error.h"

namespace atu::io {
namespace {

constexpr const char* kStage = "npy";

struct DTypeInfo {
  DType dtype;
  char kind;
  int size;
};
constexpr DTypeInfo kDTypes[] = {
    {DType::kBool, 'b', 1},  {DType::kInt8, 'i', 1},   {DType::kUInt8, 'u', 1},   {DType::kInt16, 'i', 2},
    {DType::kUInt16, 'u', 2}, {DType::kInt32, 'i', 4},  {DType::kUInt32, 'u', 4},  {DType::kInt64, 'i', 8},
    {DType::kUInt64, 'u', 8}, {DType::kFloat32, 'f', 4}, {DType::kFloat64, 'f', 8},
};

std::string header_value(const std::string& header, const std::string& key) {
  const size_t at = header.find("'" + key + "'");
  if (at == std::string::npos) return "";
  size_t start = header.find(':', at);
  if (start == std::string::npos) return "";
  ++start;
  while (start < header.size() && header[start] == ' ') ++start;
  size_t end = start;
  if (header[start] == '(') {
    end = header.find(')', start);
    return end == std::string::npos ? "" : header.substr(start, end - start + 1);
  }
  if (header[start] == '\'') {
    end = header.find('\'', start + 1);
    return end == std::string::npos ? "" : header.substr(start + 1, end - start - 1);
  }
  while (end < header.size() && header[end] != ',' && header[end] != '}') ++end;
  return header.substr(start, end - start);
}

template <typename Src, typename T>
void convert(const char* data, int64_t n, std::vector<T>& out) {
  for (int64_t i = 0; i < n; ++i) {
    Src v;
    std::memcpy(&v, data + i * static_cast<int64_t>(sizeof(Src)), sizeof(Src));
    out[i] = static_cast<T>(v);
  }
}

template <typename T>
NpyArray make_numeric(std::vector<int64_t> shape, const std::vector<T>& data, DType dtype) {
  NpyArray a;
  a.shape = std::move(shape);
  a.dtype = dtype;
  a.item_size = sizeof(T);
  if (a.size() != static_cast<int64_t>(data.size())) {
    fail(ErrorCode::kInternal, kStage, "", "shape holds {} elements, data has {}", a.size(), data.size());
  }
  a.bytes.assign(reinterpret_cast<const char*>(data.data()), data.size() * sizeof(T));
  return a;
}

std::string zip_error_text(zip_t* archive) { return archive ? zip_strerror(archive) : "unknown zip error"; }

}  // namespace

int64_t NpyArray::size() const {
  return std::accumulate(shape.begin(), shape.end(), int64_t{1}, std::multiplies<int64_t>());
}

std::string NpyArray::dtype_name() const {
  if (dtype == DType::kUnicode) return "<U" + std::to_string(item_size / 4);
  for (const auto& info : kDTypes) {
    if (info.dtype == dtype) return std::string(info.size == 1 ? "|" : "<") + info.kind + std::to_string(info.size);
  }
  return "?";
}

template <typename T>
std::vector<T> NpyArray::values(const std::string& source) const {
  if (dtype == DType::kUnicode) fail(ErrorCode::kBadFormat, kStage, source, "holds text ({}), expected numbers", dtype_name());
  const int64_t n = size();
  std::vector<T> flat(static_cast<size_t>(n));
  const char* d = bytes.data();
  switch (dtype) {
    case DType::kBool: convert<uint8_t>(d, n, flat); break;
    case DType::kInt8: convert<int8_t>(d, n, flat); break;
    case DType::kUInt8: convert<uint8_t>(d, n, flat); break;
    case DType::kInt16: convert<int16_t>(d, n, flat); break;
    case DType::kUInt16: convert<uint16_t>(d, n, flat); break;
    case DType::kInt32: convert<int32_t>(d, n, flat); break;
    case DType::kUInt32: convert<uint32_t>(d, n, flat); break;
    case DType::kInt64: convert<int64_t>(d, n, flat); break;
    case DType::kUInt64: convert<uint64_t>(d, n, flat); break;
    case DType::kFloat32: convert<float>(d, n, flat); break;
    case DType::kFloat64: convert<double>(d, n, flat); break;
    case DType::kUnicode: break;
  }
  if (!fortran_order || shape.size() < 2) return flat;
  // Fortran order: the first index varies fastest. Walk C order, computing F offsets.
  std::vector<T> c_order(flat.size());
  const size_t dims = shape.size();
  std::vector<int64_t> f_stride(dims, 1), index(dims, 0);
  for (size_t k = 1; k < dims; ++k) f_stride[k] = f_stride[k - 1] * shape[k - 1];
  for (int64_t i = 0; i < n; ++i) {
    int64_t offset = 0;
    for (size_t k = 0; k < dims; ++k) offset += index[k] * f_stride[k];
    c_order[i] = flat[offset];
    for (size_t k = dims; k-- > 0;) {
      if (++index[k] < shape[k]) break;
      index[k] = 0;
    }
  }
  return c_order;
}

template std::vector<float> NpyArray::values<float>(const std::string&) const;
template std::vector<double> NpyArray::values<double>(const std::string&) const;
template std::vector<int32_t> NpyArray::values<int32_t>(const std::string&) const;
template std::vector<int64_t> NpyArray::values<int64_t>(const std::string&) const;

std::string NpyArray::text() const {
  if (dtype != DType::kUnicode) fail(ErrorCode::kBadFormat, kStage, "", "array is {}, expected text", dtype_name());
  std::string out;
  for (size_t i = 0; i + 4 <= bytes.size(); i += 4) {
    uint32_t c;
    std::memcpy(&c, bytes.data() + i, 4);
    if (c == 0) break;
    out.push_back(c < 128 ? static_cast<char>(c) : '?');
  }
  return out;
}

NpyArray make_array(std::vector<int64_t> shape, const std::vector<float>& data) {
  return make_numeric(std::move(shape), data, DType::kFloat32);
}
NpyArray make_array(std::vector<int64_t> shape, const std::vector<double>& data) {
  return make_numeric(std::move(shape), data, DType::kFloat64);
}
NpyArray make_array(std::vector<int64_t> shape, const std::vector<int32_t>& data) {
  return make_numeric(std::move(shape), data, DType::kInt32);
}
NpyArray make_array(std::vector<int64_t> shape, const std::vector<int64_t>& data) {
  return make_numeric(std::move(shape), data, DType::kInt64);
}

std::vector<std::string> NpyArray::text_lines() const {
  std::vector<std::string> out;
  std::stringstream ss(text());
  std::string line;
  while (std::getline(ss, line)) out.push_back(line);
  return out;
}

NpyArray make_text_lines(const std::vector<std::string>& lines) {
  std::string joined;
  for (size_t i = 0; i < lines.size(); ++i) joined += (i ? "\n" : "") + lines[i];
  return make_text(joined);
}

NpyArray make_text(const std::string& ascii) {
  NpyArray a;
  a.dtype = DType::kUnicode;
  a.item_size = static_cast<int>(std::max<size_t>(1, ascii.size())) * 4;
  a.bytes.assign(static_cast<size_t>(a.item_size), '\0');
  for (size_t i = 0; i < ascii.size(); ++i) {
    const uint32_t c = static_cast<unsigned char>(ascii[i]);
    std::memcpy(a.bytes.data() + i * 4, &c, 4);
  }
  return a;
}

NpyArray parse_npy(std::string_view bytes, const std::string& source) {
  if (bytes.size() < 10 || bytes.substr(0, 6) != "\x93NUMPY") {
    fail(ErrorCode::kBadFormat, kStage, source, "not a .npy array (bad magic)");
  }
  const int major = static_cast<unsigned char>(bytes[6]);
  size_t header_len = 0, offset = 0;
  if (major == 1) {
    header_len = static_cast<unsigned char>(bytes[8]) | (static_cast<unsigned char>(bytes[9]) << 8);
    offset = 10;
  } else if (major == 2 || major == 3) {
    if (bytes.size() < 12) fail(ErrorCode::kBadFormat, kStage, source, "truncated header");
    uint32_t len;
    std::memcpy(&len, bytes.data() + 8, 4);
    header_len = len;
    offset = 12;
  } else {
    fail(ErrorCode::kUnsupported, kStage, source, ".npy format version {} is not supported", major);
  }
  if (offset + header_len > bytes.size()) fail(ErrorCode::kBadFormat, kStage, source, "truncated header");
  const std::string header(bytes.substr(offset, header_len));
  NpyArray a;
  const std::string descr = header_value(header, "descr");
  if (descr.size() < 3) fail(ErrorCode::kBadFormat, kStage, source, "header has no dtype: {}", header);
  if (descr[0] == '>') fail(ErrorCode::kUnsupported, kStage, source, "big-endian dtype {} (re-save it little-endian)", descr);
  const char kind = descr[1];
  const int size = std::atoi(descr.c_str() + 2);
  if (kind == 'O') fail(ErrorCode::kUnsupported, kStage, source, "holds pickled Python objects (dtype {}); save plain arrays", descr);
  if (kind == 'U') {
    a.dtype = DType::kUnicode;
    a.item_size = size * 4;
  } else {
    bool found = false;
    for (const auto& info : kDTypes) {
      if (info.kind == kind && info.size == size) {
        a.dtype = info.dtype;
        a.item_size = info.size;
        found = true;
      }
    }
    if (!found) fail(ErrorCode::kUnsupported, kStage, source, "dtype {} is not supported", descr);
  }
  a.fortran_order = header_value(header, "fortran_order") == "True";
  const std::string shape = header_value(header, "shape");
  if (shape.empty() || shape.front() != '(') fail(ErrorCode::kBadFormat, kStage, source, "header has no shape: {}", header);
  std::stringstream ss(shape.substr(1, shape.size() - 2));
  std::string item;
  while (std::getline(ss, item, ',')) {
    item.erase(std::remove(item.begin(), item.end(), ' '), item.end());
    if (item.empty()) continue;
    const long long dim = std::atoll(item.c_str());
    if (dim < 0) fail(ErrorCode::kBadFormat, kStage, source, "negative dimension in shape {}", shape);
    a.shape.push_back(dim);
  }
  const size_t data_start = offset + header_len;
  const size_t expected = static_cast<size_t>(a.size()) * static_cast<size_t>(a.item_size);
  if (bytes.size() - data_start < expected) {
    fail(ErrorCode::kBadFormat, kStage, source, "truncated data: shape {} needs {} bytes, file has {}", shape, expected,
         bytes.size() - data_start);
  }
  a.bytes.assign(bytes.data() + data_start, expected);
  return a;
}

std::string serialize_npy(const NpyArray& a) {
  std::string shape = "(";
  for (size_t i = 0; i < a.shape.size(); ++i) shape += std::to_string(a.shape[i]) + (a.shape.size() == 1 || i + 1 < a.shape.size() ? "," : "");
  shape += ")";
  std::string header = "{'descr': '" + a.dtype_name() + "', 'fortran_order': " + (a.fortran_order ? "True" : "False") +
                       ", 'shape': " + shape + ", }";
  // Pad so that the data starts on a 64-byte boundary, header ends with '\n'.
  const size_t unpadded = 10 + header.size() + 1;
  header.append((64 - unpadded % 64) % 64, ' ');
  header.push_back('\n');
  std::string out("\x93NUMPY\x01\x00", 8);
  out.push_back(static_cast<char>(header.size() & 0xff));
  out.push_back(static_cast<char>((header.size() >> 8) & 0xff));
  out += header;
  out += a.bytes;
  return out;
}

NpzArchive read_npz(const std::filesystem::path& path) {
  const std::string stage = "npz read";
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) fail(ErrorCode::kNotFound, stage, path.string(), "no such file");
  int error = 0;
  zip_t* raw = zip_open(path.c_str(), ZIP_RDONLY, &error);
  if (!raw) {
    zip_error_t ze;
    zip_error_init_with_code(&ze, error);
    const std::string text = zip_error_strerror(&ze);
    zip_error_fini(&ze);
    fail(ErrorCode::kBadFormat, stage, path.string(), "not a readable .npz (zip) archive: {}", text);
  }
  std::unique_ptr<zip_t, int (*)(zip_t*)> archive(raw, zip_close);
  NpzArchive arrays;
  const zip_int64_t entries = zip_get_num_entries(raw, 0);
  for (zip_int64_t i = 0; i < entries; ++i) {
    zip_stat_t st;
    if (zip_stat_index(raw, static_cast<zip_uint64_t>(i), 0, &st) != 0) continue;
    std::string name = st.name;
    if (name.size() > 4 && name.substr(name.size() - 4) == ".npy") name = name.substr(0, name.size() - 4);
    zip_file_t* file = zip_fopen_index(raw, static_cast<zip_uint64_t>(i), 0);
    if (!file) fail(ErrorCode::kBadFormat, stage, path.string(), "cannot open member '{}': {}", name, zip_error_text(raw));
    std::string bytes(static_cast<size_t>(st.size), '\0');
    const zip_int64_t got = zip_fread(file, bytes.data(), st.size);
    zip_fclose(file);
    if (got != static_cast<zip_int64_t>(st.size)) fail(ErrorCode::kBadFormat, stage, path.string(), "member '{}' is corrupt or truncated", name);
    arrays.emplace(name, parse_npy(bytes, path.string() + ":" + name));
  }
  return arrays;
}

void write_npz(const std::filesystem::path& path, const NpzArchive& arrays) {
  const std::string stage = "npz write";
  AtomicOutput out(path, stage);
  int error = 0;
  zip_t* archive = zip_open(out.temp_path().c_str(), ZIP_CREATE | ZIP_TRUNCATE, &error);
  if (!archive) fail(ErrorCode::kIo, stage, path.string(), "cannot create archive (zip error {})", error);
  std::vector<std::string> buffers;  // must live until zip_close
  buffers.reserve(arrays.size());
  for (const auto& [key, array] : arrays) {
    buffers.push_back(serialize_npy(array));
    zip_source_t* source = zip_source_buffer(archive, buffers.back().data(), buffers.back().size(), 0);
    const zip_int64_t index = source ? zip_file_add(archive, (key + ".npy").c_str(), source, ZIP_FL_OVERWRITE) : -1;
    if (index < 0) {
      if (source) zip_source_free(source);
      const std::string text = zip_error_text(archive);
      zip_discard(archive);
      fail(ErrorCode::kIo, stage, path.string(), "cannot add '{}': {}", key, text);
    }
    zip_set_file_compression(archive, static_cast<zip_uint64_t>(index), ZIP_CM_DEFLATE, 6);
    // 1980-01-01 00:00: no wall-clock time in the file, so outputs are reproducible.
    zip_file_set_dostime(archive, static_cast<zip_uint64_t>(index), 0, (0 << 9) | (1 << 5) | 1, 0);
  }
  if (zip_close(archive) != 0) {
    const std::string text = zip_error_text(archive);
    zip_discard(archive);
    fail(ErrorCode::kIo, stage, path.string(), "cannot write archive (disk full?): {}", text);
  }
  out.commit();
}

const NpyArray& require(const NpzArchive& archive, const std::string& key, const std::filesystem::path& path) {
  const auto it = archive.find(key);
  if (it == archive.end()) {
    std::string keys;
    for (const auto& [k, v] : archive) keys += (keys.empty() ? "" : ", ") + k;
    fail(ErrorCode::kBadFormat, "npz read", path.string(), "missing key '{}' (has: {})", key, keys);
  }
  return it->second;
}

}  // namespace atu::io
