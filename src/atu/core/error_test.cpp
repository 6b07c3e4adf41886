#include "atu/core/error.h"

#include <gtest/gtest.h>

namespace atu {
namespace {

TEST(Error, MessageNamesStageFileAndProblem) {
  try {
    fail(ErrorCode::kBadFormat, "mesh import", "a.obj", "expected {} faces, found {}", 3, 0);
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), "mesh import: a.obj: expected 3 faces, found 0");
    EXPECT_EQ(e.code(), ErrorCode::kBadFormat);
    EXPECT_EQ(e.stage(), "mesh import");
    EXPECT_EQ(e.path(), "a.obj");
    return;
  }
  FAIL();
}

TEST(Error, PathIsOptional) {
  const Error e(ErrorCode::kBadValue, "render", "", "width must be positive");
  EXPECT_EQ(std::string(e.what()), "render: width must be positive");
}

}  // namespace
}  // namespace atu
