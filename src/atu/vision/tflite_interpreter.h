// Runs a float32 TFLite graph (after tflite_model.h folded its fp16 and sparse constants)
// with libtorch operators: convolutions go to libtorch's CPU kernels (oneDNN), which on two
// cores run BlazePose in tens of milliseconds. Activations live in NCHW inside; inputs and
// outputs use TFLite's layout (NHWC for 4-D tensors) so results compare directly with any
// other TFLite runtime. Unsupported ops are rejected at construction, by name.
#pragma once

#include <torch/torch.h>

#include <vector>

#include "atu/vision/tflite_model.h"

namespace atu::vision {

class TfLiteInterpreter {
 public:
  // dtype: float32 for use; float64 runs the same graph as a high-precision reference.
  explicit TfLiteInterpreter(TfLiteModel model, torch::Dtype dtype = torch::kFloat32);

  const TfLiteModel& model() const { return model_; }
  // Shapes of the graph's inputs and outputs (TFLite layout).
  std::vector<int> input_shape(int index = 0) const;
  std::vector<int> output_shape(int index) const;
  int num_outputs() const { return static_cast<int>(model_.outputs.size()); }

  // inputs: float32 tensors in TFLite layout, one per graph input. Returns the outputs in
  // the graph's order, TFLite layout.
  std::vector<torch::Tensor> run(const std::vector<torch::Tensor>& inputs) const;

 private:
  struct Prepared {
    torch::Tensor weight;  // convolutions: (O, I/groups, KH, KW)
    torch::Tensor bias;    // (O) or undefined
  };
  TfLiteModel model_;
  torch::Dtype dtype_;
  std::vector<Prepared> prepared_;  // per operator
};

}  // namespace atu::vision
