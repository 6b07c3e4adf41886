#include "atu/fit/tracking_observations.h"

#include <gtest/gtest.h>

namespace atu::fit {
namespace {

// A white 8x4 frame whose left half is a grey figure (value 102), one of its pixels black.
Image half_grey_frame() {
  Image frame(8, 4, 3, 255);
  for (int y = 0; y < 4; ++y) {
    for (int x = 0; x < 4; ++x) {
      uint8_t* p = frame.at(x, y);
      p[0] = p[1] = p[2] = 102;
    }
  }
  uint8_t* p = frame.at(0, 0);
  p[0] = p[1] = p[2] = 0;
  return frame;
}

TEST(TrackingObservations, SilhouetteAndGreyLevelsAreAreaAveraged) {
  const Image frame = half_grey_frame();
  const torch::Tensor sil = frame_silhouette(frame, 2, 4, 235);  // 2x2 pixels per cell
  EXPECT_FLOAT_EQ(sil[0][0].item<float>(), 1.0f);
  EXPECT_FLOAT_EQ(sil[1][1].item<float>(), 1.0f);
  EXPECT_FLOAT_EQ(sil[0][2].item<float>(), 0.0f);
  const torch::Tensor grey = frame_intensity(frame, 2, 4);
  EXPECT_NEAR(grey[0][0].item<float>(), 3 * 0.4f / 4, 1e-6);  // three grey pixels and the black one
  EXPECT_NEAR(grey[1][0].item<float>(), 0.4f, 1e-6);
  EXPECT_NEAR(grey[1][3].item<float>(), 1.0f, 1e-6);
}

}  // namespace
}  // namespace atu::fit
