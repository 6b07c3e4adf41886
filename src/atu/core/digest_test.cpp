#include "atu/core/digest.h"

#include <gtest/gtest.h>

#include "atu/core/atomic_file.h"
#include "atu/core/testing.h"

namespace atu {
namespace {

TEST(Digest, DependsOnContentAndBoundariesNotOnFileNames) {
  EXPECT_EQ(Digest().add("abc").hex(), Digest().add("abc").hex());
  EXPECT_NE(Digest().add("ab").add("c").hex(), Digest().add("a").add("bc").hex());
  EXPECT_NE(Digest().add(1.0).hex(), Digest().add(1.0000001).hex());
  EXPECT_EQ(Digest().add("").hex().size(), 16u);
  const auto dir = testing::fresh_temp_dir("digest");
  write_file_atomic(dir / "a.txt", "same bytes", "test");
  write_file_atomic(dir / "b.txt", "same bytes", "test");
  EXPECT_EQ(Digest().add_file(dir / "a.txt").hex(), Digest().add_file(dir / "b.txt").hex());
  write_file_atomic(dir / "b.txt", "other bytes", "test");
  EXPECT_NE(Digest().add_file(dir / "a.txt").hex(), Digest().add_file(dir / "b.txt").hex());
  EXPECT_NE(Digest().add_file(dir / "missing").hex(), Digest().add_file(dir / "a.txt").hex());
}

}  // namespace
}  // namespace atu
