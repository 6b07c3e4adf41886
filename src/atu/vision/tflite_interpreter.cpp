#include "atu/vision/tflite_interpreter.h"

#include "atu/core/error.h"

namespace atu::vision {
namespace {

constexpr const char* kStage = "tflite run";

// A tensor during execution: 4-D activations are kept NCHW (nchw = true).
struct Value {
  torch::Tensor t;
  bool nchw = false;
};

torch::Tensor to_tflite_layout(const Value& v) { return v.nchw ? v.t.permute({0, 2, 3, 1}).contiguous() : v.t; }

Value from_tflite_layout(const torch::Tensor& t) {
  if (t.dim() == 4) return {t.permute({0, 3, 1, 2}).contiguous(), true};
  return {t, false};
}

torch::Tensor activate(const torch::Tensor& x, Activation a, const std::string& source) {
  switch (a) {
    case Activation::kNone: return x;
    case Activation::kRelu: return torch::relu(x);
    case Activation::kRelu6: return torch::clamp(x, 0, 6);
    case Activation::kReluN1To1: return torch::clamp(x, -1, 1);
    case Activation::kTanh: return torch::tanh(x);
  }
  fail(ErrorCode::kUnsupported, kStage, source, "fused activation {}", static_cast<int>(a));
}

// TFLite SAME padding: the output is ceil(in / stride) and the extra goes after.
std::pair<int64_t, int64_t> same_padding(int64_t in, int64_t kernel, int64_t stride, int64_t dilation) {
  const int64_t out = (in + stride - 1) / stride;
  const int64_t effective = (kernel - 1) * dilation + 1;
  const int64_t total = std::max<int64_t>(0, (out - 1) * stride + effective - in);
  return {total / 2, total - total / 2};
}

int64_t nchw_axis(int64_t nhwc_axis) {
  static const int64_t map[4] = {0, 2, 3, 1};
  return map[nhwc_axis];
}

const std::vector<int> kSupported = {0, 2, 3, 4, 5, 14, 17, 22, 23, 34};

}  // namespace

TfLiteInterpreter::TfLiteInterpreter(TfLiteModel model, torch::Dtype dtype) : model_(std::move(model)), dtype_(dtype) {
  for (const TfLiteOperator& op : model_.operators) {
    if (std::find(kSupported.begin(), kSupported.end(), op.builtin_code) == kSupported.end()) {
      fail(ErrorCode::kUnsupported, "tflite load", model_.source, "operator {} is not supported by atu's executor",
           tflite_op_name(op.builtin_code));
    }
    Prepared p;
    if (op.builtin_code == static_cast<int>(TfLiteOp::kConv2d) || op.builtin_code == static_cast<int>(TfLiteOp::kDepthwiseConv2d)) {
      const TfLiteTensor& filter = model_.tensors.at(op.inputs.at(1));
      if (filter.constant.empty() || filter.shape.size() != 4) {
        fail(ErrorCode::kUnsupported, "tflite load", model_.source, "{} with a non-constant or non-4-D filter ({})",
             tflite_op_name(op.builtin_code), filter.name);
      }
      const torch::Tensor f = torch::from_blob(const_cast<float*>(filter.constant.data()),
                                               {filter.shape[0], filter.shape[1], filter.shape[2], filter.shape[3]})
                                  .clone();
      // CONV_2D filters are [O, KH, KW, I]; DEPTHWISE_CONV_2D filters are [1, KH, KW, O].
      p.weight = (op.builtin_code == static_cast<int>(TfLiteOp::kConv2d) ? f.permute({0, 3, 1, 2}) : f.permute({3, 0, 1, 2}))
                     .to(dtype_)
                     .contiguous();
      if (op.inputs.size() > 2 && op.inputs[2] >= 0) {
        const TfLiteTensor& bias = model_.tensors.at(op.inputs[2]);
        if (!bias.constant.empty()) {
          p.bias = torch::from_blob(const_cast<float*>(bias.constant.data()), {bias.elements()}).to(dtype_).clone();
        }
      }
    }
    if (op.builtin_code == static_cast<int>(TfLiteOp::kResizeBilinear) && !op.half_pixel_centers && !op.align_corners) {
      fail(ErrorCode::kUnsupported, "tflite load", model_.source,
           "RESIZE_BILINEAR without half_pixel_centers or align_corners (legacy sampling)");
    }
    prepared_.push_back(std::move(p));
  }
}

std::vector<int> TfLiteInterpreter::input_shape(int index) const { return model_.tensors.at(model_.inputs.at(index)).shape; }
std::vector<int> TfLiteInterpreter::output_shape(int index) const { return model_.tensors.at(model_.outputs.at(index)).shape; }

std::vector<torch::Tensor> TfLiteInterpreter::run(const std::vector<torch::Tensor>& inputs) const {
  torch::NoGradGuard no_grad;
  const std::string& src = model_.source;
  if (inputs.size() != model_.inputs.size()) {
    fail(ErrorCode::kBadValue, kStage, src, "{} inputs given, the model takes {}", inputs.size(), model_.inputs.size());
  }
  std::vector<Value> values(model_.tensors.size());
  for (size_t i = 0; i < inputs.size(); ++i) {
    const std::vector<int>& shape = model_.tensors[model_.inputs[i]].shape;
    std::vector<int64_t> expected(shape.begin(), shape.end());
    if (inputs[i].sizes().vec() != expected) {
      fail(ErrorCode::kBadValue, kStage, src, "input {} is {}, the model expects {}", i, c10::str(inputs[i].sizes()),
           c10::str(c10::IntArrayRef(expected)));
    }
    values[model_.inputs[i]] = from_tflite_layout(inputs[i].to(dtype_).contiguous());
  }
  auto get = [&](int index) -> Value {
    if (values[index].t.defined()) return values[index];
    const TfLiteTensor& t = model_.tensors[index];
    if (!t.constant.empty()) {
      std::vector<int64_t> shape(t.shape.begin(), t.shape.end());
      values[index] = from_tflite_layout(torch::from_blob(const_cast<float*>(t.constant.data()), shape).to(dtype_).clone());
      return values[index];
    }
    fail(ErrorCode::kBadFormat, kStage, src, "tensor {} ({}) is read before it is written", index, t.name);
  };
  auto ints = [&](int index) {
    const TfLiteTensor& t = model_.tensors.at(index);
    if (t.constant_int.empty()) fail(ErrorCode::kUnsupported, kStage, src, "tensor {} must be a constant int32 tensor", t.name);
    return t.constant_int;
  };

  for (size_t k = 0; k < model_.operators.size(); ++k) {
    const TfLiteOperator& op = model_.operators[k];
    const std::string name = tflite_op_name(op.builtin_code);
    Value out;
    switch (static_cast<TfLiteOp>(op.builtin_code)) {
      case TfLiteOp::kConv2d:
      case TfLiteOp::kDepthwiseConv2d: {
        Value x = get(op.inputs[0]);
        if (!x.nchw) fail(ErrorCode::kUnsupported, kStage, src, "{} on a tensor that is not 4-D", name);
        const Prepared& p = prepared_[k];
        const int64_t kh = p.weight.size(2), kw = p.weight.size(3);
        torch::Tensor input = x.t;
        if (op.padding == Padding::kSame) {
          const auto ph = same_padding(input.size(2), kh, op.stride_h, op.dilation_h);
          const auto pw = same_padding(input.size(3), kw, op.stride_w, op.dilation_w);
          if (ph.first || ph.second || pw.first || pw.second) {
            input = torch::constant_pad_nd(input, {pw.first, pw.second, ph.first, ph.second}, 0);
          }
        }
        const bool depthwise = op.builtin_code == static_cast<int>(TfLiteOp::kDepthwiseConv2d);
        const int64_t groups = depthwise ? input.size(1) : 1;
        if (depthwise && p.weight.size(0) != input.size(1) * op.depth_multiplier) {
          fail(ErrorCode::kUnsupported, kStage, src, "{} with {} output channels for {} inputs", name, p.weight.size(0), input.size(1));
        }
        const std::vector<int64_t> stride{op.stride_h, op.stride_w}, dilation{op.dilation_h, op.dilation_w}, no_padding{0, 0};
        out.t = torch::conv2d(input, p.weight, p.bias, stride, no_padding, dilation, groups);
        out.t = activate(out.t, op.activation, src);
        out.nchw = true;
        break;
      }
      case TfLiteOp::kAdd: {
        Value a = get(op.inputs[0]), b = get(op.inputs[1]);
        // A 1-D constant broadcasts over channels: (C) -> (1, C, 1, 1) next to an NCHW tensor.
        auto align = [](Value v, const Value& other) {
          if (other.nchw && !v.nchw && v.t.dim() == 1) v.t = v.t.view({1, -1, 1, 1});
          return v.t;
        };
        out.t = activate(align(a, b) + align(b, a), op.activation, src);
        out.nchw = a.nchw || b.nchw;
        break;
      }
      case TfLiteOp::kPad: {
        Value x = get(op.inputs[0]);
        const std::vector<int32_t> pads = ints(op.inputs[1]);  // [rank, 2] in TFLite axis order
        if (!x.nchw || pads.size() != 8) fail(ErrorCode::kUnsupported, kStage, src, "PAD on a tensor that is not 4-D");
        if (pads[0] || pads[1]) fail(ErrorCode::kUnsupported, kStage, src, "PAD of the batch dimension");
        // torch pads the last dimension first: W, then H, then C.
        out.t = torch::constant_pad_nd(x.t, {pads[4], pads[5], pads[2], pads[3], pads[6], pads[7]}, 0);
        out.nchw = true;
        break;
      }
      case TfLiteOp::kReshape: {
        Value x = get(op.inputs[0]);
        std::vector<int> shape = op.inputs.size() > 1 && op.inputs[1] >= 0 ? ints(op.inputs[1]) : op.new_shape;
        if (shape.empty()) shape = model_.tensors[op.outputs[0]].shape;
        std::vector<int64_t> s(shape.begin(), shape.end());
        out = from_tflite_layout(to_tflite_layout(x).reshape(s).contiguous());
        break;
      }
      case TfLiteOp::kResizeBilinear: {
        Value x = get(op.inputs[0]);
        const std::vector<int32_t> size = ints(op.inputs[1]);
        if (!x.nchw || size.size() != 2) fail(ErrorCode::kUnsupported, kStage, src, "RESIZE_BILINEAR on a tensor that is not 4-D");
        // half_pixel_centers is torch's align_corners = false sampling.
        out.t = torch::upsample_bilinear2d(x.t, {size[0], size[1]}, op.align_corners);
        out.nchw = true;
        break;
      }
      case TfLiteOp::kMaxPool2d: {
        Value x = get(op.inputs[0]);
        if (!x.nchw) fail(ErrorCode::kUnsupported, kStage, src, "MAX_POOL_2D on a tensor that is not 4-D");
        torch::Tensor input = x.t;
        if (op.padding == Padding::kSame) {
          const auto ph = same_padding(input.size(2), op.filter_h, op.stride_h, 1);
          const auto pw = same_padding(input.size(3), op.filter_w, op.stride_w, 1);
          if (ph.first || ph.second || pw.first || pw.second) {
            input = torch::constant_pad_nd(input, {pw.first, pw.second, ph.first, ph.second}, -std::numeric_limits<float>::infinity());
          }
        }
        out.t = activate(torch::max_pool2d(input, {op.filter_h, op.filter_w}, {op.stride_h, op.stride_w}), op.activation, src);
        out.nchw = true;
        break;
      }
      case TfLiteOp::kLogistic: {
        Value x = get(op.inputs[0]);
        out = {torch::sigmoid(x.t), x.nchw};
        break;
      }
      case TfLiteOp::kDepthToSpace: {
        Value x = get(op.inputs[0]);
        const int64_t b = op.block_size;
        if (!x.nchw || x.t.size(1) % (b * b) != 0) fail(ErrorCode::kUnsupported, kStage, src, "DEPTH_TO_SPACE input shape");
        const int64_t n = x.t.size(0), c = x.t.size(1) / (b * b), h = x.t.size(2), w = x.t.size(3);
        // TFLite's channel order is (block row, block column, channel).
        out.t = x.t.view({n, b, b, c, h, w}).permute({0, 3, 4, 1, 5, 2}).reshape({n, c, h * b, w * b}).contiguous();
        out.nchw = true;
        break;
      }
      case TfLiteOp::kConcatenation: {
        std::vector<torch::Tensor> parts;
        bool nchw = false;
        for (int i : op.inputs) {
          Value v = get(i);
          nchw = nchw || v.nchw;
          parts.push_back(v.t);
        }
        const int64_t rank = parts[0].dim();
        int64_t axis = op.axis < 0 ? op.axis + rank : op.axis;
        if (nchw) axis = nchw_axis(axis);
        out.t = activate(torch::cat(parts, axis), op.activation, src);
        out.nchw = nchw;
        break;
      }
      default:
        fail(ErrorCode::kUnsupported, kStage, src, "operator {}", name);
    }
    values[op.outputs[0]] = out;
  }
  std::vector<torch::Tensor> outputs;
  for (int index : model_.outputs) outputs.push_back(to_tflite_layout(get(index)));
  return outputs;
}

}  // namespace atu::vision
