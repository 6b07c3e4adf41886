#include "atu/vision/tflite_model.h"

#include <cstring>
#include <functional>
#include <numeric>

#include "atu/core/atomic_file.h"
#include "atu/core/error.h"

namespace atu::vision {
namespace {

constexpr const char* kStage = "tflite load";

// Bounds-checked view of a FlatBuffer: every read names the file when it falls outside it.
class Flat {
 public:
  Flat(const std::string& bytes, std::string source) : b_(bytes), source_(std::move(source)) {}

  struct Table {
    size_t pos = 0;
    size_t vtable = 0;
    uint16_t vtable_size = 0;
  };
  struct Vector {
    size_t data = 0;
    uint32_t length = 0;
  };

  template <typename T>
  T read(size_t pos) const {
    if (pos + sizeof(T) > b_.size() || pos + sizeof(T) < pos) {
      fail(ErrorCode::kBadFormat, kStage, source_, "truncated or corrupt: offset {} outside the {} byte file", pos, b_.size());
    }
    T v;
    std::memcpy(&v, b_.data() + pos, sizeof(T));
    return v;
  }

  Table table(size_t pos) const {
    Table t;
    t.pos = pos;
    const int64_t vt = static_cast<int64_t>(pos) - read<int32_t>(pos);
    if (vt < 0) fail(ErrorCode::kBadFormat, kStage, source_, "corrupt table at offset {}", pos);
    t.vtable = static_cast<size_t>(vt);
    t.vtable_size = read<uint16_t>(t.vtable);
    return t;
  }

  // Position of a field's value, or 0 when absent.
  size_t field(const Table& t, int index) const {
    const size_t entry = 4 + 2 * static_cast<size_t>(index);
    if (entry + 2 > t.vtable_size) return 0;
    const uint16_t offset = read<uint16_t>(t.vtable + entry);
    return offset == 0 ? 0 : t.pos + offset;
  }

  template <typename T>
  T scalar(const Table& t, int index, T fallback) const {
    const size_t p = field(t, index);
    return p == 0 ? fallback : read<T>(p);
  }

  size_t deref(size_t pos) const { return pos + read<uint32_t>(pos); }

  bool has(const Table& t, int index) const { return field(t, index) != 0; }

  Table sub_table(const Table& t, int index) const {
    const size_t p = field(t, index);
    if (p == 0) fail(ErrorCode::kBadFormat, kStage, source_, "missing table field {}", index);
    return table(deref(p));
  }

  Vector vector(const Table& t, int index) const {
    const size_t p = field(t, index);
    if (p == 0) return {};
    const size_t v = deref(p);
    Vector out{v + 4, read<uint32_t>(v)};
    read<uint8_t>(out.data + (out.length ? out.length - 1 : 0));  // bounds of the first byte at least
    return out;
  }

  Table element_table(const Vector& v, uint32_t i) const { return table(deref(v.data + 4 * static_cast<size_t>(i))); }

  template <typename T>
  std::vector<T> values(const Vector& v) const {
    std::vector<T> out(v.length);
    if (v.length == 0) return out;
    if (v.data + static_cast<size_t>(v.length) * sizeof(T) > b_.size()) {
      fail(ErrorCode::kBadFormat, kStage, source_, "vector at offset {} runs past the end of the file", v.data);
    }
    std::memcpy(out.data(), b_.data() + v.data, static_cast<size_t>(v.length) * sizeof(T));
    return out;
  }

  std::string string(const Table& t, int index) const {
    const Vector v = vector(t, index);
    if (v.length == 0) return "";
    read<uint8_t>(v.data + v.length - 1);
    return std::string(b_.data() + v.data, v.length);
  }

  const std::string& bytes() const { return b_; }
  const std::string& source() const { return source_; }

 private:
  const std::string& b_;
  std::string source_;
};

float half_to_float(uint16_t h) {
  const uint32_t sign = (h & 0x8000u) << 16;
  uint32_t exponent = (h >> 10) & 0x1f;
  uint32_t mantissa = h & 0x3ffu;
  uint32_t bits;
  if (exponent == 0) {
    if (mantissa == 0) {
      bits = sign;
    } else {  // subnormal: normalise
      exponent = 127 - 15 + 1;
      while (!(mantissa & 0x400u)) {
        mantissa <<= 1;
        --exponent;
      }
      mantissa &= 0x3ffu;
      bits = sign | (exponent << 23) | (mantissa << 13);
    }
  } else if (exponent == 31) {
    bits = sign | 0x7f800000u | (mantissa << 13);
  } else {
    bits = sign | ((exponent + 127 - 15) << 23) | (mantissa << 13);
  }
  float f;
  std::memcpy(&f, &bits, 4);
  return f;
}

// Raw constant bytes of a buffer (inline data, or the offset/size form of large models).
std::string buffer_bytes(const Flat& flat, const Flat::Table& buffer) {
  const Flat::Vector data = flat.vector(buffer, 0);
  if (data.length > 0) {
    flat.read<uint8_t>(data.data + data.length - 1);
    return flat.bytes().substr(data.data, data.length);
  }
  const uint64_t offset = flat.scalar<uint64_t>(buffer, 1, 0), size = flat.scalar<uint64_t>(buffer, 2, 0);
  if (size == 0) return "";
  if (offset + size > flat.bytes().size()) fail(ErrorCode::kBadFormat, kStage, flat.source(), "buffer data outside the file");
  return flat.bytes().substr(offset, size);
}

struct Sparsity {
  std::vector<int> traversal_order;
  std::vector<int> block_map;
  struct Level {
    int format = 0;  // 0 dense, 1 CSR
    int dense_size = 0;
    std::vector<int> segments, indices;
  };
  std::vector<Level> levels;
};

std::vector<int> index_vector(const Flat& flat, const Flat::Table& metadata, int type_field, int value_field) {
  const uint8_t type = flat.scalar<uint8_t>(metadata, type_field, 0);
  if (type == 0 || !flat.has(metadata, value_field)) return {};
  const Flat::Table holder = flat.sub_table(metadata, value_field);
  const Flat::Vector v = flat.vector(holder, 0);
  std::vector<int> out;
  if (type == 1) {
    for (int32_t x : flat.values<int32_t>(v)) out.push_back(x);
  } else if (type == 2) {
    for (uint16_t x : flat.values<uint16_t>(v)) out.push_back(x);
  } else if (type == 3) {
    for (uint8_t x : flat.values<uint8_t>(v)) out.push_back(x);
  } else {
    fail(ErrorCode::kUnsupported, kStage, flat.source(), "sparse index vector type {}", type);
  }
  return out;
}

// Expands TACO-style sparse values into the dense row-major tensor of `shape`.
std::vector<float> densify(const std::vector<float>& values, const Sparsity& s, const std::vector<int>& shape,
                           const std::string& source, const std::string& tensor) {
  if (!s.block_map.empty()) fail(ErrorCode::kUnsupported, kStage, source, "block-sparse tensor {} is not supported", tensor);
  const size_t rank = shape.size();
  if (s.traversal_order.size() != rank || s.levels.size() != rank) {
    fail(ErrorCode::kBadFormat, kStage, source, "sparsity of {} does not match its rank", tensor);
  }
  std::vector<int64_t> stride(rank, 1);
  for (size_t d = rank; d-- > 1;) stride[d - 1] = stride[d] * shape[d];
  std::vector<float> dense(static_cast<size_t>(stride[0] * shape[0]), 0.0f);
  std::vector<int> coords(rank, 0);
  size_t next_value = 0;
  std::function<void(size_t, int64_t)> expand = [&](size_t level, int64_t parent) {
    if (level == rank) {
      if (next_value >= values.size()) fail(ErrorCode::kBadFormat, kStage, source, "sparse {} has too few values", tensor);
      int64_t offset = 0;
      for (size_t d = 0; d < rank; ++d) offset += coords[d] * stride[d];
      dense[static_cast<size_t>(offset)] = values[next_value++];
      return;
    }
    const Sparsity::Level& l = s.levels[level];
    const int dim = s.traversal_order[level];
    if (dim < 0 || static_cast<size_t>(dim) >= rank) fail(ErrorCode::kBadFormat, kStage, source, "bad traversal order in {}", tensor);
    if (l.format == 0) {
      for (int i = 0; i < l.dense_size; ++i) {
        coords[dim] = i;
        expand(level + 1, parent * l.dense_size + i);
      }
    } else {
      if (parent + 1 >= static_cast<int64_t>(l.segments.size())) fail(ErrorCode::kBadFormat, kStage, source, "bad CSR segments in {}", tensor);
      for (int k = l.segments[parent]; k < l.segments[parent + 1]; ++k) {
        if (k < 0 || k >= static_cast<int>(l.indices.size()) || l.indices[k] >= shape[dim]) {
          fail(ErrorCode::kBadFormat, kStage, source, "bad CSR indices in {}", tensor);
        }
        coords[dim] = l.indices[k];
        expand(level + 1, k);
      }
    }
  };
  expand(0, 0);
  return dense;
}

void read_options(const Flat& flat, const Flat::Table& op_table, TfLiteOperator& op) {
  if (!flat.has(op_table, 4)) return;
  const Flat::Table o = flat.sub_table(op_table, 4);
  switch (static_cast<TfLiteOp>(op.builtin_code)) {
    case TfLiteOp::kConv2d:
      op.padding = static_cast<Padding>(flat.scalar<int8_t>(o, 0, 0));
      op.stride_w = flat.scalar<int32_t>(o, 1, 1);
      op.stride_h = flat.scalar<int32_t>(o, 2, 1);
      op.activation = static_cast<Activation>(flat.scalar<int8_t>(o, 3, 0));
      op.dilation_w = flat.scalar<int32_t>(o, 4, 1);
      op.dilation_h = flat.scalar<int32_t>(o, 5, 1);
      break;
    case TfLiteOp::kDepthwiseConv2d:
      op.padding = static_cast<Padding>(flat.scalar<int8_t>(o, 0, 0));
      op.stride_w = flat.scalar<int32_t>(o, 1, 1);
      op.stride_h = flat.scalar<int32_t>(o, 2, 1);
      op.depth_multiplier = flat.scalar<int32_t>(o, 3, 1);
      op.activation = static_cast<Activation>(flat.scalar<int8_t>(o, 4, 0));
      op.dilation_w = flat.scalar<int32_t>(o, 5, 1);
      op.dilation_h = flat.scalar<int32_t>(o, 6, 1);
      break;
    case TfLiteOp::kMaxPool2d:
      op.padding = static_cast<Padding>(flat.scalar<int8_t>(o, 0, 0));
      op.stride_w = flat.scalar<int32_t>(o, 1, 1);
      op.stride_h = flat.scalar<int32_t>(o, 2, 1);
      op.filter_w = flat.scalar<int32_t>(o, 3, 1);
      op.filter_h = flat.scalar<int32_t>(o, 4, 1);
      op.activation = static_cast<Activation>(flat.scalar<int8_t>(o, 5, 0));
      break;
    case TfLiteOp::kAdd:
      op.activation = static_cast<Activation>(flat.scalar<int8_t>(o, 0, 0));
      break;
    case TfLiteOp::kConcatenation:
      op.axis = flat.scalar<int32_t>(o, 0, 0);
      op.activation = static_cast<Activation>(flat.scalar<int8_t>(o, 1, 0));
      break;
    case TfLiteOp::kReshape:
      for (int32_t d : flat.values<int32_t>(flat.vector(o, 0))) op.new_shape.push_back(d);
      break;
    case TfLiteOp::kResizeBilinear:
      op.align_corners = flat.scalar<uint8_t>(o, 2, 0) != 0;
      op.half_pixel_centers = flat.scalar<uint8_t>(o, 3, 0) != 0;
      break;
    case TfLiteOp::kDepthToSpace:
      op.block_size = flat.scalar<int32_t>(o, 0, 1);
      break;
    default:
      break;
  }
}

}  // namespace

std::string tflite_op_name(int code) {
  switch (code) {
    case 0: return "ADD";
    case 1: return "AVERAGE_POOL_2D";
    case 2: return "CONCATENATION";
    case 3: return "CONV_2D";
    case 4: return "DEPTHWISE_CONV_2D";
    case 5: return "DEPTH_TO_SPACE";
    case 6: return "DEQUANTIZE";
    case 9: return "FULLY_CONNECTED";
    case 14: return "LOGISTIC";
    case 17: return "MAX_POOL_2D";
    case 18: return "MUL";
    case 19: return "RELU";
    case 21: return "RELU6";
    case 22: return "RESHAPE";
    case 23: return "RESIZE_BILINEAR";
    case 25: return "SOFTMAX";
    case 32: return "CUSTOM";
    case 34: return "PAD";
    case 124: return "DENSIFY";
    default: return "builtin op " + std::to_string(code);
  }
}

int64_t TfLiteTensor::elements() const {
  return std::accumulate(shape.begin(), shape.end(), int64_t{1}, std::multiplies<int64_t>());
}

int TfLiteModel::tensor_index(const std::string& name) const {
  for (size_t i = 0; i < tensors.size(); ++i) {
    if (tensors[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

TfLiteModel parse_tflite(const std::string& bytes, const std::string& source) {
  if (bytes.size() < 16) fail(ErrorCode::kBadFormat, kStage, source, "file of {} bytes is not a TFLite model", bytes.size());
  if (bytes.compare(4, 4, "TFL3") != 0) fail(ErrorCode::kBadFormat, kStage, source, "not a TFLite model (no TFL3 identifier)");
  const Flat flat(bytes, source);
  const Flat::Table model = flat.table(flat.read<uint32_t>(0));
  TfLiteModel out;
  out.source = source;

  std::vector<int> codes;
  const Flat::Vector opcodes = flat.vector(model, 1);
  for (uint32_t i = 0; i < opcodes.length; ++i) {
    const Flat::Table c = flat.element_table(opcodes, i);
    const int deprecated = flat.scalar<int8_t>(c, 0, 0);
    const int builtin = flat.scalar<int32_t>(c, 3, 0);
    codes.push_back(std::max(deprecated, builtin));
  }
  const Flat::Vector subgraphs = flat.vector(model, 2);
  if (subgraphs.length == 0) fail(ErrorCode::kBadFormat, kStage, source, "model has no subgraph");
  const Flat::Table graph = flat.element_table(subgraphs, 0);
  const Flat::Vector buffers = flat.vector(model, 4);

  std::vector<Sparsity> sparsity;
  const Flat::Vector tensors = flat.vector(graph, 0);
  for (uint32_t i = 0; i < tensors.length; ++i) {
    const Flat::Table t = flat.element_table(tensors, i);
    TfLiteTensor tensor;
    tensor.name = flat.string(t, 3);
    for (int32_t d : flat.values<int32_t>(flat.vector(t, 0))) tensor.shape.push_back(d);
    tensor.type = flat.scalar<int8_t>(t, 1, 0);
    const uint32_t buffer = flat.scalar<uint32_t>(t, 2, 0);
    Sparsity sp;
    if (flat.has(t, 6)) {
      const Flat::Table s = flat.sub_table(t, 6);
      for (int32_t d : flat.values<int32_t>(flat.vector(s, 0))) sp.traversal_order.push_back(d);
      for (int32_t d : flat.values<int32_t>(flat.vector(s, 1))) sp.block_map.push_back(d);
      const Flat::Vector dims = flat.vector(s, 2);
      for (uint32_t k = 0; k < dims.length; ++k) {
        const Flat::Table m = flat.element_table(dims, k);
        Sparsity::Level level;
        level.format = flat.scalar<int8_t>(m, 0, 0);
        level.dense_size = flat.scalar<int32_t>(m, 1, 0);
        level.segments = index_vector(flat, m, 2, 3);
        level.indices = index_vector(flat, m, 4, 5);
        sp.levels.push_back(level);
      }
    }
    sparsity.push_back(sp);
    if (buffer > 0 && buffer < buffers.length) {
      const std::string data = buffer_bytes(flat, flat.element_table(buffers, buffer));
      if (!data.empty()) {
        if (tensor.type == 0) {
          tensor.constant.resize(data.size() / 4);
          std::memcpy(tensor.constant.data(), data.data(), tensor.constant.size() * 4);
        } else if (tensor.type == 1) {
          tensor.constant.resize(data.size() / 2);
          for (size_t k = 0; k < tensor.constant.size(); ++k) {
            uint16_t h;
            std::memcpy(&h, data.data() + 2 * k, 2);
            tensor.constant[k] = half_to_float(h);
          }
        } else if (tensor.type == 2) {
          tensor.constant_int.resize(data.size() / 4);
          std::memcpy(tensor.constant_int.data(), data.data(), tensor.constant_int.size() * 4);
        } else if (tensor.type == 4) {
          tensor.constant_int.resize(data.size() / 8);
          for (size_t k = 0; k < tensor.constant_int.size(); ++k) {
            int64_t v;
            std::memcpy(&v, data.data() + 8 * k, 8);
            tensor.constant_int[k] = static_cast<int32_t>(v);
          }
        } else {
          fail(ErrorCode::kUnsupported, kStage, source, "constant tensor {} has unsupported type {}", tensor.name, tensor.type);
        }
        if (sp.levels.empty() && tensor.type <= 1 && static_cast<int64_t>(tensor.constant.size()) != tensor.elements()) {
          fail(ErrorCode::kBadFormat, kStage, source, "constant {} holds {} values for shape of {}", tensor.name,
               tensor.constant.size(), tensor.elements());
        }
      }
    }
    out.tensors.push_back(std::move(tensor));
  }
  for (int32_t i : flat.values<int32_t>(flat.vector(graph, 1))) out.inputs.push_back(i);
  for (int32_t i : flat.values<int32_t>(flat.vector(graph, 2))) out.outputs.push_back(i);

  const Flat::Vector ops = flat.vector(graph, 3);
  const int nt = static_cast<int>(out.tensors.size());
  for (uint32_t i = 0; i < ops.length; ++i) {
    const Flat::Table o = flat.element_table(ops, i);
    TfLiteOperator op;
    const uint32_t opcode = flat.scalar<uint32_t>(o, 0, 0);
    if (opcode >= codes.size()) fail(ErrorCode::kBadFormat, kStage, source, "operator {} uses unknown opcode {}", i, opcode);
    op.builtin_code = codes[opcode];
    for (int32_t t : flat.values<int32_t>(flat.vector(o, 1))) op.inputs.push_back(t);
    for (int32_t t : flat.values<int32_t>(flat.vector(o, 2))) op.outputs.push_back(t);
    for (int t : op.inputs) {
      if (t >= nt) fail(ErrorCode::kBadFormat, kStage, source, "operator {} reads tensor {} of {}", i, t, nt);
    }
    for (int t : op.outputs) {
      if (t < 0 || t >= nt) fail(ErrorCode::kBadFormat, kStage, source, "operator {} writes tensor {} of {}", i, t, nt);
    }
    read_options(flat, o, op);

    // Fold constant DENSIFY and DEQUANTIZE into float32 constants.
    if ((op.builtin_code == static_cast<int>(TfLiteOp::kDensify) || op.builtin_code == static_cast<int>(TfLiteOp::kDequantize)) &&
        op.inputs.size() == 1 && op.outputs.size() == 1 && op.inputs[0] >= 0 && out.tensors[op.inputs[0]].is_constant()) {
      TfLiteTensor& in = out.tensors[op.inputs[0]];
      TfLiteTensor& result = out.tensors[op.outputs[0]];
      if (op.builtin_code == static_cast<int>(TfLiteOp::kDensify)) {
        result.constant = densify(in.constant, sparsity[op.inputs[0]], result.shape, source, in.name);
        ++out.folded_densify;
      } else {
        result.constant = in.constant;
        ++out.folded_dequantize;
      }
      if (static_cast<int64_t>(result.constant.size()) != result.elements()) {
        fail(ErrorCode::kBadFormat, kStage, source, "folded constant {} has {} values for shape of {}", result.name,
             result.constant.size(), result.elements());
      }
      result.type = 0;
      continue;
    }
    out.operators.push_back(std::move(op));
  }
  return out;
}

TfLiteModel load_tflite(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    fail(ErrorCode::kNotFound, kStage, path.string(),
         "model file missing; run ./setup.sh (it installs npm @mediapipe/pose@0.5.1675469404 into the atu data dir)");
  }
  return parse_tflite(read_file(path, kStage), path.string());
}

}  // namespace atu::vision
