#include "atu/geometry/normalize.h"

#include <gtest/gtest.h>

#include "atu/core/error.h"
#include "atu/geometry/primitives.h"

namespace atu::geometry {
namespace {

// A blocky person, Y-up, feet at y=0, head at y=1.75, arms out to the sides (T-pose) when
// t_pose, else down along the body.
TriangleMesh block_person(bool t_pose) {
  using V = Eigen::Vector3f;
  TriangleMesh m = make_box(V(0, 1.15f, 0), V(0.36f, 0.6f, 0.2f));          // torso
  m = concatenate(m, make_uv_sphere(V(0, 1.62f, 0), 0.12f, 8, 12));         // head
  m = concatenate(m, make_box(V(-0.1f, 0.43f, 0), V(0.13f, 0.86f, 0.14f)));  // legs
  m = concatenate(m, make_box(V(0.1f, 0.43f, 0), V(0.13f, 0.86f, 0.14f)));
  if (t_pose) {
    m = concatenate(m, make_box(V(-0.6f, 1.38f, 0), V(0.85f, 0.09f, 0.09f)));
    m = concatenate(m, make_box(V(0.6f, 1.38f, 0), V(0.85f, 0.09f, 0.09f)));
  } else {
    m = concatenate(m, make_box(V(-0.25f, 1.1f, 0), V(0.09f, 0.6f, 0.09f)));
    m = concatenate(m, make_box(V(0.25f, 1.1f, 0), V(0.09f, 0.6f, 0.09f)));
  }
  return m;
}

TriangleMesh rotated(const TriangleMesh& m, const Eigen::Matrix3f& r) {
  return {transform_vertices(m.vertices, r, 1.0f, Eigen::Vector3f::Zero()), m.faces};
}

TEST(UpAxis, ParsesNamesAndRejectsOthers) {
  EXPECT_EQ(parse_up_axis("auto"), UpAxis::kAuto);
  EXPECT_EQ(parse_up_axis("z"), UpAxis::kPosZ);
  EXPECT_EQ(parse_up_axis("-y"), UpAxis::kNegY);
  EXPECT_THROW(parse_up_axis("up"), Error);
}

TEST(UpAxis, RotationsTakeTheAxisToPlusY) {
  const std::pair<UpAxis, Eigen::Vector3f> cases[] = {
      {UpAxis::kPosX, {1, 0, 0}}, {UpAxis::kNegX, {-1, 0, 0}}, {UpAxis::kPosY, {0, 1, 0}},
      {UpAxis::kNegY, {0, -1, 0}}, {UpAxis::kPosZ, {0, 0, 1}}, {UpAxis::kNegZ, {0, 0, -1}}};
  for (const auto& [axis, direction] : cases) {
    const Eigen::Matrix3f r = rotation_to_y_up(axis);
    EXPECT_NEAR((r * direction - Eigen::Vector3f(0, 1, 0)).norm(), 0, 1e-6) << up_axis_name(axis);
    EXPECT_NEAR(r.determinant(), 1.0f, 1e-6);
  }
  // Blender's front (-Y) becomes atu's front (+Z).
  EXPECT_NEAR((rotation_to_y_up(UpAxis::kPosZ) * Eigen::Vector3f(0, -1, 0) - Eigen::Vector3f(0, 0, 1)).norm(), 0, 1e-6);
}

TEST(UpAxis, DetectsStandingPersonInEveryOrientation) {
  for (bool t_pose : {false, true}) {
    const TriangleMesh person = block_person(t_pose);
    EXPECT_EQ(detect_up_axis(person).axis, UpAxis::kPosY) << detect_up_axis(person).reason;
    // Z-up (as Blender stores it): the inverse of the +Z correction.
    const Eigen::Matrix3f z_up = rotation_to_y_up(UpAxis::kPosZ).transpose();
    EXPECT_EQ(detect_up_axis(rotated(person, z_up)).axis, UpAxis::kPosZ) << t_pose;
    // Upside down.
    const Eigen::Matrix3f flip = rotation_to_y_up(UpAxis::kNegY);
    EXPECT_EQ(detect_up_axis(rotated(person, flip)).axis, UpAxis::kNegY) << t_pose << detect_up_axis(rotated(person, flip)).reason;
    // Lying along X, head at +X.
    const Eigen::Matrix3f x_up = rotation_to_y_up(UpAxis::kPosX).transpose();
    EXPECT_EQ(detect_up_axis(rotated(person, x_up)).axis, UpAxis::kPosX) << t_pose;
  }
}

TEST(Normalization, UnitHeightCentredAndInvertible) {
  const TriangleMesh person = rotated(block_person(false), rotation_to_y_up(UpAxis::kPosZ).transpose());
  const Normalization n = compute_normalization(person, UpAxis::kAuto);
  EXPECT_EQ(n.up, UpAxis::kPosZ);
  const MatX3f normalized = n.apply(person.vertices);
  const Eigen::AlignedBox3f box = bounding_box(normalized);
  EXPECT_NEAR(box.sizes().y(), 1.0f, 1e-5);
  EXPECT_NEAR(box.center().norm(), 0.0f, 1e-5);
  EXPECT_NEAR((n.invert(normalized) - person.vertices).cwiseAbs().maxCoeff(), 0.0f, 1e-5);
}

TEST(Normalization, FlatMeshAlongUpIsAnError) {
  TriangleMesh flat;
  flat.vertices.resize(3, 3);
  flat.vertices << 0, 0, 0, 1, 0, 0, 0, 0, 1;
  flat.faces.resize(1, 3);
  flat.faces << 0, 1, 2;
  EXPECT_THROW(compute_normalization(flat, UpAxis::kPosY), Error);
}

}  // namespace
}  // namespace atu::geometry
