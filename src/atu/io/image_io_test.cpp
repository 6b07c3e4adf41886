#include "atu/io/image_io.h"

#include <gtest/gtest.h>

#include "atu/core/atomic_file.h"
#include "atu/core/error.h"
#include "atu/core/testing.h"

namespace atu::io {
namespace {

Image gradient(int w, int h) {
  Image image(w, h, 3);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      uint8_t* p = image.at(x, y);
      p[0] = static_cast<uint8_t>(x * 255 / (w - 1));
      p[1] = static_cast<uint8_t>(y * 255 / (h - 1));
      p[2] = 128;
    }
  }
  return image;
}

TEST(ImageIo, PngRoundTripIsExact) {
  const auto dir = testing::fresh_temp_dir("png");
  const Image image = gradient(37, 21);
  write_image(dir / "g.png", image);
  const Image back = read_image(dir / "g.png");
  EXPECT_EQ(back.width, 37);
  EXPECT_EQ(back.height, 21);
  EXPECT_EQ(back.pixels, image.pixels);
}

TEST(ImageIo, JpegRoundTripIsClose) {
  const auto dir = testing::fresh_temp_dir("jpg");
  const Image image = gradient(64, 48);
  write_image(dir / "g.jpg", image);
  const Image back = read_image(dir / "g.jpg");
  ASSERT_EQ(back.pixels.size(), image.pixels.size());
  double error = 0;
  for (size_t i = 0; i < image.pixels.size(); ++i) error += std::abs(back.pixels[i] - image.pixels[i]);
  EXPECT_LT(error / image.pixels.size(), 3.0);
}

TEST(ImageIo, ReadsRealPhotos) {
  const auto path = testing::opencv_data_dir() / "messi5.jpg";
  ATU_REQUIRE_FILE(path);
  const Image image = read_image(path);
  EXPECT_EQ(image.width, 548);
  EXPECT_EQ(image.height, 342);
}

TEST(ImageIo, GarbageIsABadFormatError) {
  const auto dir = testing::fresh_temp_dir("garbage_png");
  write_file_atomic(dir / "x.png", "this is not a png", "test");
  try {
    read_image(dir / "x.png");
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kBadFormat);
    EXPECT_NE(std::string(e.what()).find("x.png"), std::string::npos);
  }
  EXPECT_THROW(read_image(dir / "missing.png"), Error);
}

TEST(ImageIo, UnknownExtensionLeavesNoFile) {
  const auto dir = testing::fresh_temp_dir("img_ext");
  EXPECT_THROW(write_image(dir / "x.tiff", gradient(4, 4)), Error);
  EXPECT_TRUE(std::filesystem::is_empty(dir));
}

}  // namespace
}  // namespace atu::io
