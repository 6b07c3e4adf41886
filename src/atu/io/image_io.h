// PNG / JPEG (and BMP, TGA, GIF first frame) through stb_image, Debian's libstb.
#pragma once

#include <filesystem>

#include "atu/core/image.h"

namespace atu::io {

// Decodes to `channels` channels (3: RGB, 4: RGBA, 1: grey). Throws atu::Error naming the
// file: kNotFound, kBadFormat (not an image, truncated).
Image read_image(const std::filesystem::path& path, int channels = 3);

// Format from the extension: .png or .jpg/.jpeg (quality 95). Atomic.
void write_image(const std::filesystem::path& path, const Image& image);

bool is_image_path(const std::filesystem::path& path);

// Resampled to width x height (stb_image_resize, filtered for downsampling); the same
// channels. Throws atu::Error (kBadValue) for an empty image or a non-positive size.
Image resize_image(const Image& image, int width, int height);

// Mean absolute difference per channel value (0..255) of two images of one size and
// channel count; throws atu::Error (kBadValue) otherwise.
double mean_absolute_difference(const Image& a, const Image& b);

}  // namespace atu::io
