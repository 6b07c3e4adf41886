#include "atu/geometry/figures.h"

#include <gtest/gtest.h>

#include "atu/geometry/primitives.h"

namespace atu::geometry {
namespace {

// A stand-in "person": a tall box (torso and legs) with a head sphere on top, touching it.
TriangleMesh person(float x) {
  return concatenate(make_box({x, 0.8f, 0}, {0.4f, 1.6f, 0.25f}), make_uv_sphere({x, 1.7f, 0}, 0.12f, 8, 12));
}

TEST(Figures, TouchingPartsAreOneFigure) {
  const TriangleMesh one = person(0);
  const std::vector<Figure> f = separate_figures(one.vertices, one.faces);
  ASSERT_EQ(f.size(), 1u);
  EXPECT_EQ(f[0].vertices.size(), static_cast<size_t>(one.vertices.rows()));
  EXPECT_NEAR(f[0].height, 1.82f, 1e-4);
}

TEST(Figures, TwoPeopleApartAreTwoFiguresAndASmallPropIsNone) {
  TriangleMesh two = concatenate(person(0), person(1.5f));
  two = concatenate(two, make_uv_sphere({0.75f, 0.1f, 0.6f}, 0.1f, 6, 8));  // a ball on the floor
  const std::vector<Figure> f = separate_figures(two.vertices, two.faces);
  ASSERT_EQ(f.size(), 2u);
  EXPECT_EQ(f[0].vertices.size(), f[1].vertices.size());
}

}  // namespace
}  // namespace atu::geometry
