#include "atu/core/median.h"

#include <gtest/gtest.h>

namespace atu {
namespace {

TEST(Median, OddAndEvenCounts) {
  EXPECT_EQ(median({5.0}), 5.0);
  EXPECT_EQ(median({3.0, 1.0, 2.0}), 2.0);
  EXPECT_EQ(median({4.0, 1.0, 3.0, 2.0}), 2.5);
  EXPECT_EQ(median({1.0, 100.0, 2.0, 2.0, -50.0}), 2.0);  // outliers do not move it
}

}  // namespace
}  // namespace atu
