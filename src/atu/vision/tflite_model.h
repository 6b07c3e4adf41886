// Reads a TensorFlow Lite flatbuffer (.tflite) into plain structures: tensors (shape, type,
// constant data), operators (builtin code, inputs, outputs, options) and the graph's inputs
// and outputs. A small reader over the buffer (FlatBuffers' binary layout is simple: tables
// with vtables, offsets to vectors and strings) instead of generated code, because Debian's
// flatbuffers package does not ship TensorFlow Lite's schema.
//
// At load, constant FLOAT16 weights behind DEQUANTIZE and sparse weights behind DENSIFY (the
// BlazePose detector's 1x1 convolutions) are folded into dense float32 constants, so the
// executor only sees float32 graphs.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace atu::vision {

enum class TfLiteOp {
  kAdd = 0,
  kConcatenation = 2,
  kConv2d = 3,
  kDepthwiseConv2d = 4,
  kDepthToSpace = 5,
  kDequantize = 6,
  kLogistic = 14,
  kMaxPool2d = 17,
  kReshape = 22,
  kResizeBilinear = 23,
  kPad = 34,
  kDensify = 124,
};

std::string tflite_op_name(int builtin_code);

enum class Padding { kSame = 0, kValid = 1 };
enum class Activation { kNone = 0, kRelu = 1, kReluN1To1 = 2, kRelu6 = 3, kTanh = 4 };

struct TfLiteTensor {
  std::string name;
  std::vector<int> shape;
  int type = 0;                 // TensorType: 0 float32, 1 float16, 2 int32, ...
  std::vector<float> constant;  // float32 constants (empty for activations)
  std::vector<int32_t> constant_int;  // int32 constants (shapes, paddings)
  bool is_constant() const { return !constant.empty() || !constant_int.empty(); }
  int64_t elements() const;
};

struct TfLiteOperator {
  int builtin_code = -1;
  std::vector<int> inputs, outputs;  // tensor indices (-1: optional input absent)
  // Options of the ops atu runs (others stay default).
  Padding padding = Padding::kSame;
  int stride_w = 1, stride_h = 1;
  int dilation_w = 1, dilation_h = 1;
  int depth_multiplier = 1;
  int filter_w = 1, filter_h = 1;
  Activation activation = Activation::kNone;
  int axis = 0;
  int block_size = 1;
  bool align_corners = false, half_pixel_centers = false;
  std::vector<int> new_shape;
};

struct TfLiteModel {
  std::string source;
  std::vector<TfLiteTensor> tensors;
  std::vector<TfLiteOperator> operators;  // in execution order, DEQUANTIZE/DENSIFY folded away
  std::vector<int> inputs, outputs;
  int folded_dequantize = 0, folded_densify = 0;

  int tensor_index(const std::string& name) const;  // -1 if absent
};

// Throws atu::Error naming the file: kNotFound, kBadFormat (not a TFLite flatbuffer, offsets
// outside the file, malformed sparsity), kUnsupported (an op atu does not run, named).
TfLiteModel load_tflite(const std::filesystem::path& path);
TfLiteModel parse_tflite(const std::string& bytes, const std::string& source);

}  // namespace atu::vision
