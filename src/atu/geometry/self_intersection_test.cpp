#include "atu/geometry/self_intersection.h"

#include <gtest/gtest.h>

#include "atu/geometry/primitives.h"

namespace atu::geometry {
namespace {

TEST(SelfIntersection, ClosedSphereHasNone) {
  const TriangleMesh s = make_uv_sphere({0, 0, 0}, 1, 24, 32);
  EXPECT_EQ(count_self_intersections(s.vertices, s.faces), 0);
}

TEST(SelfIntersection, TwoInterpenetratingBoxesAreFound) {
  const TriangleMesh a = make_box({0, 0, 0}, {1, 1, 1});
  const TriangleMesh b = make_box({0.5f, 0.3f, 0.2f}, {1, 1, 1});
  const TriangleMesh both = concatenate(a, b);
  EXPECT_GT(count_self_intersections(both.vertices, both.faces), 0);
  const TriangleMesh apart = concatenate(a, make_box({3, 0, 0}, {1, 1, 1}));
  EXPECT_EQ(count_self_intersections(apart.vertices, apart.faces), 0);
}

TEST(SelfIntersection, EachCrossingPairIsCountedOnce) {
  // One triangle piercing another.
  MatX3f v(6, 3);
  v << -1, 0, -1, 1, 0, -1, 0, 0, 1,  // in the y = 0 plane
      0, -1, 0, 0, 1, 0.2f, 0.1f, 1, -0.3f;
  MatX3i f(2, 3);
  f << 0, 1, 2, 3, 4, 5;
  EXPECT_EQ(count_self_intersections(v, f), 1);
}

}  // namespace
}  // namespace atu::geometry
