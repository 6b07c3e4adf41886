#include "atu/pipeline/npz_tensor.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "atu/core/error.h"

namespace atu::pipeline {
namespace {

// The error read_npz_tensor throws for `key` of npz, or a failure if it throws none.
Error error_of(const io::NpzArchive& npz, const std::string& key, const std::optional<std::vector<int64_t>>& shape) {
  try {
    read_npz_tensor(npz, key, "tracking.npz", "export", shape);
  } catch (const Error& e) {
    return e;
  }
  ADD_FAILURE() << "no error for '" << key << "'";
  return Error(ErrorCode::kInternal, "", "", "");
}

TEST(NpzTensor, ReadsStoredShapesScalarsAndDoubles) {
  io::NpzArchive npz;
  npz["pose"] = io::make_array({2, 3}, std::vector<float>{1, 2, 3, 4, 5, 6});
  npz["scale"] = io::make_array({}, std::vector<double>{0.5});
  const torch::Tensor pose = read_npz_tensor(npz, "pose", "r.npz", "registration");
  EXPECT_EQ(pose.sizes().vec(), (std::vector<int64_t>{2, 3}));
  EXPECT_EQ(pose.scalar_type(), torch::kFloat32);
  EXPECT_FLOAT_EQ(pose[1][2].item<float>(), 6.0f);
  EXPECT_EQ(read_npz_tensor(npz, "scale", "r.npz", "registration").dim(), 0);
  EXPECT_DOUBLE_EQ(read_npz_tensor(npz, "scale", "r.npz", "registration").item<double>(), 0.5);
  // A shape asked for reshapes the stored values.
  EXPECT_EQ(read_npz_tensor(npz, "pose", "r.npz", "registration", {{3, 2}}).sizes().vec(), (std::vector<int64_t>{3, 2}));
  // Values round-trip through float_values in C order, from any strides.
  EXPECT_EQ(float_values(pose.t()), (std::vector<float>{1, 4, 2, 5, 3, 6}));
}

TEST(NpzTensor, RefusesMissingKeysWrongCountsAndNonFiniteValues) {
  io::NpzArchive npz;
  npz["pose"] = io::make_array({2, 3}, std::vector<float>{1, 2, 3, 4, 5, 6});
  npz["trans"] = io::make_array({3}, std::vector<float>{0, std::numeric_limits<float>::quiet_NaN(), 0});
  npz["fps"] = io::make_array({}, std::vector<float>{std::numeric_limits<float>::infinity()});
  npz["model"] = io::make_text("smpl");

  const Error missing = error_of(npz, "betas", std::nullopt);
  EXPECT_EQ(missing.code(), ErrorCode::kBadFormat);
  EXPECT_NE(std::string(missing.what()).find("betas"), std::string::npos) << missing.what();

  const Error count = error_of(npz, "pose", {{24, 3}});
  EXPECT_EQ(count.code(), ErrorCode::kBadFormat);
  EXPECT_EQ(count.stage(), "export");
  EXPECT_NE(std::string(count.what()).find("expected 72"), std::string::npos) << count.what();

  for (const char* key : {"trans", "fps"}) {
    const Error bad = error_of(npz, key, std::nullopt);
    EXPECT_EQ(bad.code(), ErrorCode::kBadValue);
    EXPECT_NE(std::string(bad.what()).find("NaN or Inf"), std::string::npos) << bad.what();
    EXPECT_NE(std::string(bad.what()).find("tracking.npz"), std::string::npos) << bad.what();
  }
  EXPECT_EQ(error_of(npz, "model", std::nullopt).code(), ErrorCode::kBadFormat);  // text, not numbers
}

}  // namespace
}  // namespace atu::pipeline
