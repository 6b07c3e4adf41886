// `atu video sheet`: a contact sheet of a video (every k-th frame, scaled down, in a grid),
// to look at a generated or tracked clip where no video player is at hand.
#include <algorithm>

#include "atu/cli/command.h"
#include "atu/core/error.h"
#include "atu/core/log.h"
#include "atu/io/image_io.h"
#include "atu/io/video_io.h"

namespace atu::cli {
namespace {

// Box-filtered downscale by an integer factor.
Image shrink(const Image& in, int factor) {
  Image out(in.width / factor, in.height / factor, in.channels);
  for (int y = 0; y < out.height; ++y) {
    for (int x = 0; x < out.width; ++x) {
      for (int c = 0; c < in.channels; ++c) {
        int sum = 0;
        for (int dy = 0; dy < factor; ++dy) {
          for (int dx = 0; dx < factor; ++dx) sum += in.at(x * factor + dx, y * factor + dy)[c];
        }
        out.at(x, y)[c] = static_cast<uint8_t>(sum / (factor * factor));
      }
    }
  }
  return out;
}

}  // namespace

void add_video_commands(CLI::App& app, Commands& commands) {
  CLI::App* video = app.add_subcommand("video", "Video utilities");
  video->require_subcommand(1);
  struct SheetOptions {
    std::string input, output;
    int every = 15, columns = 10, shrink = 4;
  };
  auto o = std::make_shared<SheetOptions>();
  CLI::App* sheet = video->add_subcommand("sheet", "Write a contact sheet: every N-th frame, shrunk, in a grid (.png)");
  sheet->add_option("video", o->input, "Video or frame folder")->required();
  sheet->add_option("-o,--output", o->output, "Output image")->required();
  sheet->add_option("--every", o->every, "Take every N-th frame")->check(CLI::Range(1, 100000))->capture_default_str();
  sheet->add_option("--columns", o->columns, "Frames per row")->check(CLI::Range(1, 100))->capture_default_str();
  sheet->add_option("--shrink", o->shrink, "Downscale factor")->check(CLI::Range(1, 32))->capture_default_str();
  commands.push_back({sheet, [o] {
    io::VideoReader reader(o->input);
    std::vector<Image> tiles;
    Image frame;
    for (int k = 0; reader.read(frame); ++k) {
      if (k % o->every == 0) tiles.push_back(shrink(frame, o->shrink));
    }
    if (tiles.empty()) fail(ErrorCode::kBadFormat, "video sheet", o->input, "no frames");
    const int cols = std::min<int>(o->columns, static_cast<int>(tiles.size()));
    const int rows = (static_cast<int>(tiles.size()) + cols - 1) / cols;
    const int w = tiles[0].width, h = tiles[0].height;
    Image out(w * cols, h * rows, 3, 255);
    for (size_t i = 0; i < tiles.size(); ++i) {
      const int ox = static_cast<int>(i % cols) * w, oy = static_cast<int>(i / cols) * h;
      for (int y = 0; y < h; ++y) std::copy_n(tiles[i].at(0, y), w * 3, out.at(ox, oy + y));
    }
    io::write_image(o->output, out);
    spdlog::info("wrote {} ({} frames)", o->output, tiles.size());
  }});
}

}  // namespace atu::cli
