// Puts an input mesh into atu's normalised frame (the paper's "unit scale, centred at the
// origin"): up is +Y, the front faces +Z (glTF / SMPL convention), the height along up is
// 1 and the bounding-box centre is the origin.
//
// Humanoid meshes arrive Y-up (OBJ, glTF, FBX), Z-up (Blender, many scans) or lying down, so
// the up axis is detected when not given: the body axis is the longest extent, unless two
// extents are close (T-pose: arm span ~ height), where it is the one along which surface
// area is spread out rather than concentrated in the middle (arms are thin). The sign puts
// the end with two separate blobs (the feet) at the bottom.
#pragma once

#include <string>

#include "atu/geometry/triangle_mesh.h"

namespace atu::geometry {

enum class UpAxis { kAuto, kPosX, kNegX, kPosY, kNegY, kPosZ, kNegZ };

// "auto", "x", "y", "z", "+x", "-x", ...; throws atu::Error (kBadValue) otherwise.
UpAxis parse_up_axis(const std::string& text);
std::string up_axis_name(UpAxis axis);  // "+y", ...

struct UpAxisDetection {
  UpAxis axis = UpAxis::kPosY;
  std::string reason;  // one line for the log: why this axis and this sign
};

UpAxisDetection detect_up_axis(const TriangleMesh& mesh);

// normalized = scale * rotation * input + offset (a similarity, normalized_from_input).
struct Normalization {
  Eigen::Matrix3f rotation = Eigen::Matrix3f::Identity();
  float scale = 1.0f;
  Eigen::Vector3f offset = Eigen::Vector3f::Zero();
  UpAxis up = UpAxis::kPosY;
  std::string up_reason;

  MatX3f apply(const MatX3f& input_vertices) const;
  MatX3f invert(const MatX3f& normalized_vertices) const;
};

// Rotation taking the given axis to +Y, keeping the file's notion of front towards +Z.
Eigen::Matrix3f rotation_to_y_up(UpAxis axis);

// up = kAuto runs detect_up_axis. Throws atu::Error (kBadValue) for a mesh with no height.
Normalization compute_normalization(const TriangleMesh& mesh, UpAxis up);

}  // namespace atu::geometry
