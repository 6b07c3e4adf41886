#include "atu/io/bvh.h"

#include <gtest/gtest.h>

#include <random>

#include "atu/core/atomic_file.h"
#include "atu/core/error.h"
#include "atu/core/testing.h"

namespace atu::io {
namespace {

std::filesystem::path assimp_bvh(const std::string& name) { return testing::assimp_models_dir() / "BVH" / name; }

// A two-joint skeleton with the given rotation order and frames.
std::string small_bvh(const std::string& order, const std::string& frames_block, int frames) {
  std::string channels;
  for (char axis : order) channels += std::string(" ") + axis + "rotation";
  return "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition" + channels +
         "\n  JOINT Chest\n  {\n    OFFSET 0 10 0\n    CHANNELS 3" + channels +
         "\n    End Site\n    {\n      OFFSET 0 5 0\n    }\n  }\n}\nMOTION\nFrames: " + std::to_string(frames) +
         "\nFrame Time: 0.0333333\n" + frames_block;
}

// The rotation a joint's channels give for three angles (degrees) in channel order.
Eigen::Matrix3d rotation_of(const BvhJoint& joint, const Eigen::Vector3d& angles) {
  std::vector<double> row(joint.first_channel + joint.channels.size(), 0.0);
  int k = 0;
  for (size_t c = 0; c < joint.channels.size(); ++c) {
    if (joint.channels[c] >= BvhChannel::kXrotation) row[joint.first_channel + c] = angles[k++];
  }
  return bvh_local_rotation(joint, row.data());
}

ErrorCode error_code_of(const std::string& text) {
  try {
    parse_bvh(text, "test.bvh");
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("test.bvh"), std::string::npos) << e.what();
    return e.code();
  }
  ADD_FAILURE() << "no error";
  return ErrorCode::kInternal;
}

TEST(Bvh, ReadsCmuMotionBuilderClip) {
  ATU_REQUIRE_FILE(assimp_bvh("01_01.bvh"));
  const BvhMotion m = read_bvh(assimp_bvh("01_01.bvh"));
  EXPECT_EQ(m.num_frames(), 2752);
  EXPECT_NEAR(m.fps(), 120.0, 1e-3);
  EXPECT_EQ(m.num_joints(), 31);
  EXPECT_EQ(m.num_channels(), 6 + 30 * 3);
  EXPECT_EQ(m.joints[0].name, "Hips");
  EXPECT_EQ(m.joints[m.joint_index("LeftUpLeg")].parent, m.joint_index("LHipJoint"));
  const BvhPose rest = bvh_pose(m, -1);
  // Y up: the head is above the hips in the rest pose.
  EXPECT_GT(rest.world_position[m.joint_index("Head")].y(), rest.world_position[0].y() + 5.0);
}

TEST(Bvh, ReadsBoxingClipWithZxyOrderAndAnExtraFrame) {
  ATU_REQUIRE_FILE(assimp_bvh("Boxing_Toes.bvh"));
  const BvhMotion m = read_bvh(assimp_bvh("Boxing_Toes.bvh"));
  EXPECT_EQ(m.num_frames(), 3069);  // declared; the file holds one more, which is ignored
  EXPECT_NEAR(m.fps(), 100.0, 1e-6);
  EXPECT_EQ(m.num_joints(), 21);
  EXPECT_EQ(m.joints[1].channels[0], BvhChannel::kZrotation);
  EXPECT_EQ(m.joints[1].channels[1], BvhChannel::kXrotation);
}

TEST(Bvh, ReadsCmu3dsMaxClips) {
  for (const char* name : {"131_01.bvh", "131_03.bvh"}) {
    const auto path = testing::shared_data_dir() / "mocap" / name;
    ATU_REQUIRE_FILE(path);
    const BvhMotion m = read_bvh(path);
    EXPECT_NEAR(m.fps(), 120.0, 1e-3) << name;
    EXPECT_EQ(m.num_joints(), 31) << name;
    EXPECT_GE(m.joint_index("LeftCollar"), 0);
    EXPECT_GT(m.num_frames(), 500) << name;
  }
  const BvhMotion m = read_bvh(testing::shared_data_dir() / "mocap" / "131_01.bvh");
  EXPECT_EQ(m.num_frames(), 994);
}

TEST(Bvh, FormatParseRoundTrip) {
  ATU_REQUIRE_FILE(assimp_bvh("Boxing_Toes.bvh"));
  BvhMotion m = read_bvh(assimp_bvh("Boxing_Toes.bvh"));
  m.values.conservativeResize(20, Eigen::NoChange);
  const BvhMotion back = parse_bvh(format_bvh(m), "round trip");
  ASSERT_EQ(back.num_joints(), m.num_joints());
  ASSERT_EQ(back.num_frames(), 20);
  for (int j = 0; j < m.num_joints(); ++j) {
    EXPECT_EQ(back.joints[j].name, m.joints[j].name);
    EXPECT_EQ(back.joints[j].parent, m.joints[j].parent);
    EXPECT_EQ(back.joints[j].channels, m.joints[j].channels);
    EXPECT_LT((back.joints[j].offset - m.joints[j].offset).norm(), 1e-6);
    EXPECT_EQ(back.joints[j].end_site.has_value(), m.joints[j].end_site.has_value());
  }
  EXPECT_LT((back.values - m.values).cwiseAbs().maxCoeff(), 1e-5);
  EXPECT_NEAR(back.frame_time, m.frame_time, 1e-7);
}

TEST(Bvh, ChannelOrderDefinesTheRotationProduct) {
  // ZXY: Rz * Rx * Ry, degrees.
  const BvhMotion m = parse_bvh(small_bvh("ZXY", "0 0 0 30 40 50 0 0 0\n", 1), "zxy");
  const Eigen::Matrix3d expected = (Eigen::AngleAxisd(30 * M_PI / 180, Eigen::Vector3d::UnitZ()) *
                                    Eigen::AngleAxisd(40 * M_PI / 180, Eigen::Vector3d::UnitX()) *
                                    Eigen::AngleAxisd(50 * M_PI / 180, Eigen::Vector3d::UnitY()))
                                       .toRotationMatrix();
  const BvhPose pose = bvh_pose(m, 0);
  EXPECT_LT((pose.world_rotation[0] - expected).norm(), 1e-9);
  // The child sits at the rotated offset.
  EXPECT_LT((pose.world_position[1] - expected * Eigen::Vector3d(0, 10, 0)).norm(), 1e-9);
}

TEST(Bvh, EulerAnglesReproduceRotationsInEveryOrderAndStayContinuous) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (const char* order : {"XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"}) {
    const BvhMotion m = parse_bvh(small_bvh(order, "0 0 0 0 0 0 0 0 0\n", 1), order);
    const BvhJoint& joint = m.joints[1];
    for (int trial = 0; trial < 50; ++trial) {
      const Eigen::Matrix3d r = Eigen::Quaterniond(Eigen::Vector4d(u(rng), u(rng), u(rng), u(rng)).normalized()).toRotationMatrix();
      const Eigen::Vector3d angles = bvh_euler_angles(joint, r, Eigen::Vector3d::Zero());
      EXPECT_LT((rotation_of(joint, angles) - r).norm(), 1e-9) << order;
    }
    // A steady spin about the first channel's axis (away from gimbal lock): angles change
    // smoothly past 180 degrees instead of wrapping.
    const int first_axis = order[0] - 'X', second_axis = order[1] - 'X';
    Eigen::Vector3d previous = Eigen::Vector3d::Zero();
    for (int step = 0; step <= 72; ++step) {
      const Eigen::Matrix3d r =
          Eigen::AngleAxisd(step * 10.0 * M_PI / 180, Eigen::Vector3d::Unit(first_axis)).toRotationMatrix() *
          Eigen::AngleAxisd(0.3, Eigen::Vector3d::Unit(second_axis)).toRotationMatrix();
      const Eigen::Vector3d angles = bvh_euler_angles(joint, r, previous);
      EXPECT_LT((rotation_of(joint, angles) - r).norm(), 1e-9);
      if (step > 0) EXPECT_LT((angles - previous).cwiseAbs().maxCoeff(), 25.0) << order << " step " << step;
      previous = angles;
    }
  }
}

TEST(Bvh, BadInputGetsClearErrors) {
  const std::string good = small_bvh("ZXY", "0 0 0 0 0 0 0 0 0\n1 2 3 4 5 6 7 8 9\n", 2);
  EXPECT_NO_THROW(parse_bvh(good, "test.bvh"));
  // Truncated in the frame block and in the hierarchy.
  EXPECT_EQ(error_code_of(good.substr(0, good.size() - 8)), ErrorCode::kBadFormat);
  EXPECT_EQ(error_code_of(good.substr(0, 60)), ErrorCode::kBadFormat);
  EXPECT_EQ(error_code_of(small_bvh("ZXY", "0 0 0 nan 0 0 0 0 0\n", 1)), ErrorCode::kBadValue);
  EXPECT_EQ(error_code_of(small_bvh("ZXY", "0 0 0 inf 0 0 0 0 0\n", 1)), ErrorCode::kBadValue);
  EXPECT_EQ(error_code_of(small_bvh("ZXY", "", 0)), ErrorCode::kBadFormat);
  EXPECT_EQ(error_code_of("HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 1 Wrotation\n}\nMOTION\nFrames: 1\n"
                          "Frame Time: 0.01\n0\n"),
            ErrorCode::kBadFormat);
  EXPECT_EQ(error_code_of("not a bvh file"), ErrorCode::kBadFormat);
  std::string bad_time = good;
  bad_time.replace(bad_time.find("0.0333333"), 9, "0");
  EXPECT_EQ(error_code_of(bad_time), ErrorCode::kBadFormat);
  try {
    read_bvh("/nonexistent/clip.bvh");
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kNotFound);
  }
}

TEST(Bvh, WriteIsAtomicAndReadable) {
  const auto dir = testing::fresh_temp_dir("bvh_write");
  const BvhMotion m = parse_bvh(small_bvh("XYZ", "1 2 3 10 20 30 5 6 7\n", 1), "w");
  write_bvh(dir / "out.bvh", m);
  const BvhMotion back = read_bvh(dir / "out.bvh");
  EXPECT_LT((back.values - m.values).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir), std::filesystem::directory_iterator()), 1);
}

}  // namespace
}  // namespace atu::io
