// BVH motion capture (Biovision hierarchy): the skeleton with per-joint offsets and channel
// lists, and the per-frame channel values. Read and written by hand: no Debian package
// reads BVH into a skeleton and frames (assimp's importer keeps only keyframed nodes and
// drops the channel order), and the format is a small text grammar.
//
// Conventions (those of the CMU, MotionBuilder and 3ds Max exports): a joint's local
// rotation is the product of its rotation channels in the order listed (ZXY means
// Rz * Rx * Ry), in degrees; a joint's local translation is its OFFSET plus its position
// channels (roots carry absolute positions with a zero offset); world = parent * local.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "atu/core/matrix_types.h"

namespace atu::io {

enum class BvhChannel { kXposition, kYposition, kZposition, kXrotation, kYrotation, kZrotation };

struct BvhJoint {
  std::string name;
  int parent = -1;                       // index into BvhMotion::joints, -1 for the root
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();  // from the parent, file units
  std::vector<BvhChannel> channels;
  int first_channel = 0;                 // column of its first channel in the frame values
  std::optional<Eigen::Vector3d> end_site;  // offset of an End Site child
};

struct BvhMotion {
  std::string source;              // file it came from (for messages)
  std::vector<BvhJoint> joints;    // parents before children
  Eigen::MatrixXd values;          // (frames, channels), degrees and file units
  double frame_time = 1.0 / 30.0;  // seconds

  int num_frames() const { return static_cast<int>(values.rows()); }
  int num_channels() const { return static_cast<int>(values.cols()); }
  int num_joints() const { return static_cast<int>(joints.size()); }
  double fps() const { return 1.0 / frame_time; }
  int joint_index(const std::string& name) const;  // exact name, -1 if absent
};

// World-frame pose of every joint for one frame.
struct BvhPose {
  std::vector<Eigen::Matrix3d> local_rotation;  // (J)
  std::vector<Eigen::Matrix3d> world_rotation;  // (J)
  std::vector<Eigen::Vector3d> world_position;  // (J)
};

// Throws atu::Error naming the file: kNotFound, kBadFormat (grammar, channel names, a
// truncated frame block, NaN or infinite values, zero frames, a non-positive frame time).
BvhMotion read_bvh(const std::filesystem::path& path);
BvhMotion parse_bvh(const std::string& text, const std::string& source);

// Text in the same grammar (6 decimals); write_bvh is atomic.
std::string format_bvh(const BvhMotion& motion);
void write_bvh(const std::filesystem::path& path, const BvhMotion& motion);

// frame < 0: the rest pose (all channels zero: offsets only).
BvhPose bvh_pose(const BvhMotion& motion, int frame);
// The local rotation of one joint from its channel values (degrees) in channel order.
Eigen::Matrix3d bvh_local_rotation(const BvhJoint& joint, const double* frame_values);
// Euler angles (degrees) for the joint's rotation channel order that reproduce `rotation`,
// choosing the solution nearest `previous` (so angle tracks do not jump by 360).
Eigen::Vector3d bvh_euler_angles(const BvhJoint& joint, const Eigen::Matrix3d& rotation,
                                 const Eigen::Vector3d& previous);

}  // namespace atu::io
