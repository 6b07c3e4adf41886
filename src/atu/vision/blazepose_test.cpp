#include "atu/vision/blazepose.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "atu/core/atomic_file.h"
#include "atu/core/error.h"
#include "atu/core/testing.h"
#include "atu/io/image_io.h"
#include "atu/vision/landmark_joints.h"
#include "atu/vision/model_files.h"
#include "atu/vision/one_euro_filter.h"

namespace atu::vision {
namespace {
namespace fs = std::filesystem;

bool models_installed() { return fs::exists(models_dir() / "pose_landmark_full.tflite") && fs::exists(models_dir() / "pose_detection.tflite"); }

#define ATU_REQUIRE_MODELS()                                                                        \
  do {                                                                                              \
    if (!models_installed()) GTEST_SKIP() << "BlazePose models not installed (run ./setup.sh)";      \
  } while (0)

BlazePose& pose() {
  static BlazePose p;
  return p;
}

TEST(BlazePose, AnchorsAreMediaPipes) {
  const auto anchors = pose_detector_anchors();
  ASSERT_EQ(anchors.size(), 2254u);
  EXPECT_NEAR(anchors[0].x(), 0.5 / 28, 1e-12);
  EXPECT_NEAR(anchors[2].x(), 1.5 / 28, 1e-12);  // two anchors per cell
  EXPECT_NEAR(anchors.back().x(), 6.5 / 7, 1e-12);
}

// The independent implementation's whole pipeline on messi5.jpg (blazepose-golden/README.md),
// in MediaPipe's pixel convention (atu's minus half a pixel).
TEST(BlazePose, ReproducesTheGoldenPipelineOnMessi) {
  ATU_REQUIRE_MODELS();
  const fs::path photo = testing::opencv_data_dir() / "messi5.jpg";
  ATU_REQUIRE_FILE(photo);
  const Image image = io::read_image(photo);
  const PoseResult r = pose().detect(image);
  ASSERT_TRUE(r.found);
  ASSERT_TRUE(r.detection.has_value());
  EXPECT_NEAR(r.detection->score, 0.945, 0.005);
  EXPECT_NEAR(r.roi.cx - 0.5, 266.8, 1.0);
  EXPECT_NEAR(r.roi.cy - 0.5, 227.4, 1.0);
  EXPECT_NEAR(r.roi.width, 418.1, 1.0);
  EXPECT_NEAR(r.roi.rotation * 180 / M_PI, -10.9, 0.2);
  EXPECT_NEAR(r.pose_flag, 1.0, 0.01);
  struct Expected {
    int index;
    double x, y;
  };
  const Expected golden[] = {{0, 250.1, 113.9},  {11, 271.0, 127.6}, {12, 201.7, 137.3}, {15, 348.5, 166.4}, {16, 103.3, 102.1},
                             {23, 290.1, 223.6}, {24, 251.0, 243.3}, {27, 404.9, 261.5}, {28, 282.6, 310.8}};
  double worst = 0;
  for (const Expected& g : golden) {
    worst = std::max(worst, std::hypot(r.landmarks[g.index].x - 0.5 - g.x, r.landmarks[g.index].y - 0.5 - g.y));
  }
  std::printf("messi5: worst landmark difference %.2f px over the whole pipeline\n", worst);
  // The region differs from the golden's by under a pixel; the landmark model then moves
  // the right ankle by 3.3 px (every other landmark within 1.5 px).
  EXPECT_LT(worst, 4.0);
  // With the golden region itself, the landmark stage alone agrees to a pixel.
  RotatedRect roi;
  roi.cx = 266.8 + 0.5;
  roi.cy = 227.4 + 0.5;
  roi.width = roi.height = 418.1;
  roi.rotation = -10.9 * M_PI / 180;
  const PoseResult fixed = pose().run_landmarks(image, roi);
  double worst_fixed = 0;
  for (const Expected& g : golden) {
    worst_fixed = std::max(worst_fixed, std::hypot(fixed.landmarks[g.index].x - 0.5 - g.x, fixed.landmarks[g.index].y - 0.5 - g.y));
  }
  std::printf("messi5: worst landmark difference %.2f px from the golden region\n", worst_fixed);
  EXPECT_LT(worst_fixed, 1.1);
}

TEST(BlazePose, LandmarksLandOnThePersonInRealPhotos) {
  ATU_REQUIRE_MODELS();
  for (const char* name : {"messi5.jpg", "basketball1.png"}) {
    const fs::path photo = testing::opencv_data_dir() / name;
    if (!fs::exists(photo)) continue;
    const Image image = io::read_image(photo);
    const PoseResult r = pose().detect(image);
    ASSERT_TRUE(r.found) << name;
    const Detection& d = *r.detection;
    // Key landmarks inside the (generously grown) person box, shoulders above hips above ankles.
    for (int k : {0, 11, 12, 23, 24}) {
      EXPECT_GT(r.landmarks[k].x, d.xmin - 0.5 * d.width) << name << " " << k;
      EXPECT_LT(r.landmarks[k].x, d.xmin + 1.5 * d.width) << name << " " << k;
      EXPECT_GT(r.landmarks[k].y, d.ymin - 0.5 * d.height) << name << " " << k;
      EXPECT_LT(r.landmarks[k].y, d.ymin + 2.0 * d.height) << name << " " << k;
    }
    EXPECT_LT(r.landmarks[0].y, r.landmarks[23].y) << name;
    EXPECT_LT(0.5 * (r.landmarks[11].y + r.landmarks[12].y), 0.5 * (r.landmarks[23].y + r.landmarks[24].y)) << name;
  }
}

// The mirrored second reading, labels exchanged back, lands beside the plain one: a
// mirrored crop mapped back wrongly, or labels left crossed, would put the left shoulder and
// hip on the right side or many pixels off.
TEST(BlazePose, TheMirroredReadingAveragesBesideThePlainOne) {
  ATU_REQUIRE_MODELS();
  const fs::path photo = testing::opencv_data_dir() / "messi5.jpg";
  if (!fs::exists(photo)) GTEST_SKIP() << "opencv-doc's messi5.jpg not installed";
  const Image image = io::read_image(photo);
  const PoseResult plain = pose().detect(image);
  BlazePoseOptions options;
  options.mirror_average = true;
  BlazePose mirrored_too(options);
  const PoseResult averaged = mirrored_too.detect(image);
  ASSERT_TRUE(plain.found);
  ASSERT_TRUE(averaged.found);
  EXPECT_EQ(averaged.roi.cx, plain.roi.cx);  // the same detection, the same crop
  double worst = 0;
  for (int k : {0, 11, 12, 13, 14, 15, 16, 23, 24, 25, 26}) {
    worst = std::max(worst, std::hypot(averaged.landmarks[k].x - plain.landmarks[k].x, averaged.landmarks[k].y - plain.landmarks[k].y));
    // The metric points across the image within 8 cm (a wrongly signed mirrored x would put
    // the average of the right wrist ~70 cm off); their depth is the model's guess, and its
    // mirrored guess of this torso's lean differs by 15 cm.
    EXPECT_LT((averaged.world[k] - plain.world[k]).head<2>().norm(), 0.08) << k;
  }
  EXPECT_LT(worst, 12.0);
  // The mirrored reading did get in, in both halves: one whose labels were left crossed would
  // be refused by the halves' check and leave the plain reading as it was.
  for (const auto& [first, last] : {std::pair{0, 23}, std::pair{23, 33}}) {
    double moved = 0;
    for (int k = first; k < last; ++k) {
      moved = std::max(moved, std::hypot(averaged.landmarks[k].x - plain.landmarks[k].x, averaged.landmarks[k].y - plain.landmarks[k].y));
    }
    EXPECT_GT(moved, 0.1) << "landmarks " << first << "-" << last - 1;
  }
  std::printf("messi5: the mirror average lies at most %.1f px from the plain reading\n", worst);
  for (int pair : {11, 23}) {  // the left ends stay on the plain reading's side
    EXPECT_GT((averaged.landmarks[pair].x - averaged.landmarks[pair + 1].x) * (plain.landmarks[pair].x - plain.landmarks[pair + 1].x), 0);
  }
}

TEST(BlazePose, EmptyAndTinyImagesGiveNoPerson) {
  ATU_REQUIRE_MODELS();
  EXPECT_FALSE(pose().detect(Image(320, 240, 3, 0)).found);      // black
  EXPECT_FALSE(pose().detect(Image(320, 240, 3, 255)).found);    // white
  EXPECT_FALSE(pose().detect(Image(1, 1, 3, 128)).found);        // 1 x 1
  Image noise(200, 200, 3);
  for (size_t i = 0; i < noise.pixels.size(); ++i) noise.pixels[i] = static_cast<uint8_t>((i * 2654435761u) >> 24);
  EXPECT_FALSE(pose().detect(noise).found);
}

TEST(BlazePose, MissingModelNamesTheInstallCommand) {
  ::setenv("ATU_MODELS_DIR", "/nonexistent/atu-models", 1);
  try {
    BlazePose p;
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("setup.sh"), std::string::npos) << e.what();
  }
  ::unsetenv("ATU_MODELS_DIR");
  EXPECT_THROW(landmark_model_path("medium"), Error);
}

TEST(OneEuro, SmoothsJitterAndFollowsMotion) {
  OneEuroFilter f(OneEuroParameters{1.0, 0.0, 1.0});
  double noisy_error = 0, filtered_error = 0;
  for (int i = 0; i < 300; ++i) {
    const double truth = 1.0, noise = ((i * 7919) % 100) / 1000.0 - 0.05;
    const double y = f.filter(truth + noise, i / 30.0);
    if (i > 30) {
      noisy_error += std::abs(noise);
      filtered_error += std::abs(y - truth);
    }
  }
  EXPECT_LT(filtered_error, 0.5 * noisy_error);
  // With speed adaptation, a ramp is followed closely.
  OneEuroFilter g(OneEuroParameters{0.05, 80, 1.0});
  double y = 0;
  for (int i = 0; i < 60; ++i) y = g.filter(i * 0.01, i / 30.0);
  EXPECT_NEAR(y, 0.59, 0.05);
}

TEST(LandmarkJoints, MapsBlazePoseToSmplNames) {
  std::array<Landmark, 33> lm;
  for (int k = 0; k < 33; ++k) lm[k] = {static_cast<double>(k), 2.0 * k, 0, 0.9, 0.9};
  lm[24].visibility = 0.2;
  const MappedJoints j = smpl_joints_from_landmarks(lm);
  EXPECT_DOUBLE_EQ(j.position[0].x(), 23.5);  // pelvis = mid-hip
  EXPECT_DOUBLE_EQ(j.confidence[0], 0.2);     // the less visible hip
  EXPECT_DOUBLE_EQ(j.position[18].x(), 13);   // left elbow
  EXPECT_DOUBLE_EQ(j.position[12].x(), 11.5); // neck = mid-shoulder
  for (int k = 0; k < 24; ++k) EXPECT_NEAR(smpl_from_blazepose().row(k).sum(), 1.0, 1e-12) << k;
}

}  // namespace
}  // namespace atu::vision
