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

}  // namespace atu::io
