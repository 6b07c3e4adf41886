#include "atu/io/npy.h"

#include <gtest/gtest.h>

#include "atu/core/atomic_file.h"
#include "atu/core/error.h"
#include "atu/core/testing.h"

namespace atu::io {
namespace {

TEST(Npy, NpzRoundTripKeepsShapesTypesAndText) {
  const auto dir = testing::fresh_temp_dir("npz");
  NpzArchive out;
  out["v"] = make_array({2, 3}, std::vector<float>{1, 2, 3, 4, 5, 6});
  out["f"] = make_array({1, 3}, std::vector<int64_t>{0, 1, 2});
  out["d"] = make_array({}, std::vector<double>{2.5});
  out["gender"] = make_text("neutral");
  write_npz(dir / "a.npz", out);
  const NpzArchive in = read_npz(dir / "a.npz");
  ASSERT_EQ(in.size(), 4u);
  EXPECT_EQ(in.at("v").shape, (std::vector<int64_t>{2, 3}));
  EXPECT_EQ(in.at("v").values<float>(), (std::vector<float>{1, 2, 3, 4, 5, 6}));
  EXPECT_EQ(in.at("f").dtype, DType::kInt64);
  EXPECT_EQ(in.at("f").values<int32_t>(), (std::vector<int32_t>{0, 1, 2}));
  EXPECT_TRUE(in.at("d").shape.empty());
  EXPECT_EQ(in.at("d").values<double>()[0], 2.5);
  EXPECT_EQ(in.at("gender").text(), "neutral");
  EXPECT_EQ(in.at("gender").dtype_name(), "<U7");
}

TEST(Npy, SameArraysGiveByteIdenticalFiles) {
  const auto dir = testing::fresh_temp_dir("npz_determinism");
  NpzArchive a;
  a["x"] = make_array({4}, std::vector<float>{1, 2, 3, 4});
  write_npz(dir / "1.npz", a);
  write_npz(dir / "2.npz", a);
  EXPECT_EQ(read_file(dir / "1.npz", "test"), read_file(dir / "2.npz", "test"));
}

TEST(Npy, FortranOrderIsReturnedInCOrder) {
  // numpy.asfortranarray([[1, 2, 3], [4, 5, 6]]) stores 1 4 2 5 3 6.
  NpyArray a = make_array({2, 3}, std::vector<double>{1, 4, 2, 5, 3, 6});
  a.fortran_order = true;
  const NpyArray back = parse_npy(serialize_npy(a), "test");
  EXPECT_TRUE(back.fortran_order);
  EXPECT_EQ(back.values<double>(), (std::vector<double>{1, 2, 3, 4, 5, 6}));
  // Three dimensions (V,3,S) as SMPL's shapedirs sometimes are.
  std::vector<float> c(2 * 3 * 4), f(2 * 3 * 4);
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 4; ++k) {
        const float v = 100.0f * i + 10.0f * j + k;
        c[(i * 3 + j) * 4 + k] = v;
        f[i + 2 * (j + 3 * k)] = v;
      }
  NpyArray fa = make_array({2, 3, 4}, f);
  fa.fortran_order = true;
  EXPECT_EQ(parse_npy(serialize_npy(fa), "test").values<float>(), c);
}

TEST(Npy, ReadsTheGoldenBlazePoseOutputs) {
  const auto path = testing::shared_data_dir() / "blazepose-golden" / "pose_detection.npz";
  ATU_REQUIRE_FILE(path);
  const NpzArchive golden = read_npz(path);
  EXPECT_EQ(golden.at("arr_0").shape, (std::vector<int64_t>{1, 2254, 12}));
  EXPECT_EQ(golden.at("arr_1").shape, (std::vector<int64_t>{1, 2254, 1}));
}

TEST(Npy, BadFilesGiveTypedErrors) {
  const auto dir = testing::fresh_temp_dir("npz_bad");
  EXPECT_THROW(read_npz(dir / "missing.npz"), Error);
  write_file_atomic(dir / "garbage.npz", "PK garbage", "test");
  EXPECT_THROW(read_npz(dir / "garbage.npz"), Error);
  const std::string good = serialize_npy(make_array({100}, std::vector<float>(100, 1.0f)));
  EXPECT_THROW(parse_npy(good.substr(0, good.size() - 8), "cut"), Error);
  EXPECT_THROW(parse_npy("not numpy at all", "junk"), Error);
  NpzArchive a;
  a["x"] = make_array({1}, std::vector<float>{1});
  try {
    require(a, "v_template", "model.npz");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("v_template"), std::string::npos);
  }
}

}  // namespace
}  // namespace atu::io
