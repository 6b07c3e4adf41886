#include "atu/io/image_io.h"

#include <stb/stb_image.h>
#include <stb/stb_image_write.h>
#include <stb/stb_image_resize.h>

#include <algorithm>
#include <cstdlib>
#include <cctype>
#include <string>

#include "atu/core/atomic_file.h"
#include "atu/core/error.h"

namespace atu::io {
namespace {

std::string lower_extension(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext;
}

void append_to_string(void* context, void* data, int size) {
  static_cast<std::string*>(context)->append(static_cast<const char*>(data), static_cast<size_t>(size));
}

}  // namespace

bool is_image_path(const std::filesystem::path& path) {
  const std::string ext = lower_extension(path);
  return ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".bmp" || ext == ".tga";
}

Image read_image(const std::filesystem::path& path, int channels) {
  const std::string bytes = read_file(path, "image read");
  int w = 0, h = 0, c = 0;
  unsigned char* data = stbi_load_from_memory(reinterpret_cast<const stbi_uc*>(bytes.data()),
                                              static_cast<int>(bytes.size()), &w, &h, &c, channels);
  if (!data) fail(ErrorCode::kBadFormat, "image read", path.string(), "cannot decode: {}", stbi_failure_reason());
  Image image;
  image.width = w;
  image.height = h;
  image.channels = channels;
  image.pixels.assign(data, data + static_cast<size_t>(w) * h * channels);
  stbi_image_free(data);
  return image;
}

void write_image(const std::filesystem::path& path, const Image& image) {
  if (image.width <= 0 || image.height <= 0 || image.pixels.size() != static_cast<size_t>(image.width) * image.height * image.channels) {
    fail(ErrorCode::kInternal, "image write", path.string(), "image {}x{}x{} has {} bytes", image.width, image.height,
         image.channels, image.pixels.size());
  }
  const std::string ext = lower_extension(path);
  std::string encoded;
  int ok = 0;
  if (ext == ".png") {
    ok = stbi_write_png_to_func(append_to_string, &encoded, image.width, image.height, image.channels,
                                image.pixels.data(), image.width * image.channels);
  } else if (ext == ".jpg" || ext == ".jpeg") {
    ok = stbi_write_jpg_to_func(append_to_string, &encoded, image.width, image.height, image.channels,
                                image.pixels.data(), 95);
  } else {
    fail(ErrorCode::kUnsupported, "image write", path.string(), "unknown image extension '{}' (write .png or .jpg)", ext);
  }
  if (!ok) fail(ErrorCode::kIo, "image write", path.string(), "encoder failed");
  write_file_atomic(path, encoded, "image write");
}

Image resize_image(const Image& image, int width, int height) {
  if (image.empty() || width <= 0 || height <= 0) {
    fail(ErrorCode::kBadValue, "image resize", "", "cannot resize a {}x{} image to {}x{}", image.width, image.height, width,
         height);
  }
  if (image.width == width && image.height == height) return image;
  Image out(width, height, image.channels);
  if (!stbir_resize_uint8(image.pixels.data(), image.width, image.height, 0, out.pixels.data(), width, height, 0,
                          image.channels)) {
    fail(ErrorCode::kInternal, "image resize", "", "stb_image_resize failed");
  }
  return out;
}

double mean_absolute_difference(const Image& a, const Image& b) {
  if (a.width != b.width || a.height != b.height || a.channels != b.channels || a.empty()) {
    fail(ErrorCode::kBadValue, "image compare", "", "images of {}x{}x{} and {}x{}x{} cannot be compared", a.width, a.height,
         a.channels, b.width, b.height, b.channels);
  }
  double sum = 0;
  for (size_t i = 0; i < a.pixels.size(); ++i) sum += std::abs(int(a.pixels[i]) - int(b.pixels[i]));
  return sum / static_cast<double>(a.pixels.size());
}

}  // namespace atu::io
