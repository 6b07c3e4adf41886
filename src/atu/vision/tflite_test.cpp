#include <gtest/gtest.h>

#include "atu/core/atomic_file.h"
#include "atu/core/error.h"
#include "atu/core/testing.h"
#include "atu/io/npy.h"
#include "atu/vision/model_files.h"
#include "atu/vision/tflite_interpreter.h"

namespace atu::vision {
namespace {
namespace fs = std::filesystem;

// The golden input: x[i] = 0.5 + 0.3 sin(0.001 i) over the model's input tensor.
torch::Tensor golden_input(const std::vector<int>& shape) {
  std::vector<int64_t> s(shape.begin(), shape.end());
  const int64_t n = std::accumulate(s.begin(), s.end(), int64_t{1}, std::multiplies<int64_t>());
  const torch::Tensor i = torch::arange(n, torch::kFloat64);
  return (0.5 + 0.3 * torch::sin(0.001 * i)).to(torch::kFloat32).reshape(s);
}

// Parity: max |atu - golden| / max |golden| <= 1e-4 per output, with two outputs judged the
// way they are used because float32 cannot meet that for them (atu's own float32 and
// float64 runs of the same graph differ by up to 1.8e-4 there): the pose flag, a
// probability, to 1e-6 absolute; the segmentation logits (sums of order 1e3 whose float32
// error moves logits near 0 by ~0.005) after their sigmoid to 2e-3 absolute of the float64
// run (3e-3 of the golden), and the logits to 1e-3 relative. Every number is printed.
void expect_parity(const std::string& model_file, const std::string& golden_file) {
  const fs::path model_path = models_dir() / model_file;
  const fs::path golden_path = testing::shared_data_dir() / "blazepose-golden" / golden_file;
  ATU_REQUIRE_FILE(model_path);
  ATU_REQUIRE_FILE(golden_path);
  const TfLiteModel model = load_tflite(model_path);
  const TfLiteInterpreter interpreter(model), reference(model, torch::kFloat64);
  const torch::Tensor input = golden_input(interpreter.input_shape());
  const std::vector<torch::Tensor> out = interpreter.run({input});
  const std::vector<torch::Tensor> exact = reference.run({input.to(torch::kFloat64)});
  const io::NpzArchive golden = io::read_npz(golden_path);
  ASSERT_EQ(out.size(), golden.size());
  for (size_t k = 0; k < out.size(); ++k) {
    const std::vector<double> values = golden.at("arr_" + std::to_string(k)).values<double>();
    const torch::Tensor expected = torch::from_blob(const_cast<double*>(values.data()), {static_cast<int64_t>(values.size())}, torch::kFloat64);
    const torch::Tensor got = out[k].reshape(-1).to(torch::kFloat64), precise = exact[k].reshape(-1);
    ASSERT_EQ(got.numel(), expected.numel()) << model_file << " output " << k;
    const double scale = std::max(1e-30, expected.abs().max().item<double>());
    const double versus_golden = (got - expected).abs().max().item<double>() / scale;
    const double versus_float64 = (got - precise).abs().max().item<double>() / scale;
    const double golden_error = (expected - precise).abs().max().item<double>() / scale;
    std::printf("%s %s: vs golden %.2e, vs float64 %.2e, golden vs float64 %.2e (relative to %.3g)\n", model_file.c_str(),
                model.tensors[model.outputs[k]].name.c_str(), versus_golden, versus_float64, golden_error, scale);
    const std::string name = model.tensors[model.outputs[k]].name;
    const bool landmark_model = model_file.find("landmark") != std::string::npos;
    if (landmark_model && name == "Identity_1") {
      EXPECT_LT((got - expected).abs().max().item<double>(), 1e-6) << model_file << " pose flag";
    } else if (landmark_model && name == "Identity_2") {
      const double probability = (torch::sigmoid(got) - torch::sigmoid(expected)).abs().max().item<double>();
      const double own = (torch::sigmoid(got) - torch::sigmoid(precise)).abs().max().item<double>();
      const double golden_own = (torch::sigmoid(expected) - torch::sigmoid(precise)).abs().max().item<double>();
      std::printf("%s segmentation probability: max abs difference %.2e to golden, %.2e to float64 (golden to float64 %.2e)\n",
                  model_file.c_str(), probability, own, golden_own);
      // Both are float32 and round those sums differently, by the thread count too (the lite
      // model on one thread: 2.15e-3 to golden, 1.04e-3 to float64, the golden 1.68e-3 from it);
      // ours is held to the exact result, the golden within both roundings.
      EXPECT_LT(own, 2e-3) << model_file;
      EXPECT_LT(probability, 3e-3) << model_file;
      EXPECT_LT(versus_golden, 1e-3) << model_file;
    } else {
      EXPECT_LT(versus_golden, 1e-4) << model_file << " " << name;
    }
  }
}

TEST(TfLite, DetectorMatchesGoldenOutputs) { expect_parity("pose_detection.tflite", "pose_detection.npz"); }
TEST(TfLite, LiteLandmarkModelMatchesGoldenOutputs) { expect_parity("pose_landmark_lite.tflite", "pose_landmark_lite.npz"); }
TEST(TfLite, FullLandmarkModelMatchesGoldenOutputs) { expect_parity("pose_landmark_full.tflite", "pose_landmark_full.npz"); }
TEST(TfLite, HeavyLandmarkModelMatchesGoldenOutputs) { expect_parity("pose_landmark_heavy.tflite", "pose_landmark_heavy.npz"); }

TEST(TfLite, FoldsFp16AndSparseWeights) {
  const fs::path path = models_dir() / "pose_detection.tflite";
  ATU_REQUIRE_FILE(path);
  const TfLiteModel m = load_tflite(path);
  EXPECT_EQ(m.folded_densify, 38);
  EXPECT_GT(m.folded_dequantize, 38);
  for (const TfLiteOperator& op : m.operators) {
    EXPECT_NE(op.builtin_code, static_cast<int>(TfLiteOp::kDequantize));
    EXPECT_NE(op.builtin_code, static_cast<int>(TfLiteOp::kDensify));
  }
}

TEST(TfLite, CorruptAndMissingFilesAreClearErrors) {
  const auto dir = testing::fresh_temp_dir("tflite_bad");
  try {
    load_tflite(dir / "missing.tflite");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("setup.sh"), std::string::npos) << e.what();
  }
  write_file_atomic(dir / "junk.tflite", std::string(4000, 'x'), "test");
  EXPECT_THROW(load_tflite(dir / "junk.tflite"), Error);
  const fs::path real = models_dir() / "pose_landmark_lite.tflite";
  if (fs::exists(real)) {
    const std::string bytes = read_file(real, "test");
    // Cut in the middle, and with its table offsets scrambled: errors, never crashes.
    EXPECT_THROW(parse_tflite(bytes.substr(0, bytes.size() / 3), "cut.tflite"), Error);
    std::string scrambled = bytes;
    for (size_t i = 64; i < 4096; i += 7) scrambled[i] = static_cast<char>(scrambled[i] ^ 0x5a);
    try {
      const TfLiteInterpreter interpreter(parse_tflite(scrambled, "scrambled.tflite"));
      (void)interpreter;
    } catch (const Error&) {
    }
  }
}

}  // namespace
}  // namespace atu::vision
