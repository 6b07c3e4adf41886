#include "atu/core/atomic_file.h"

#include <gtest/gtest.h>

#include "atu/core/error.h"
#include "atu/core/testing.h"

namespace atu {
namespace {
namespace fs = std::filesystem;

TEST(AtomicFile, WritesAndReadsBack) {
  const fs::path dir = testing::fresh_temp_dir("atomic_write");
  write_file_atomic(dir / "sub" / "a.txt", "hello", "test");
  EXPECT_EQ(read_file(dir / "sub" / "a.txt", "test"), "hello");
  // Only the final file remains; the temporary name is gone.
  EXPECT_EQ(std::distance(fs::directory_iterator(dir / "sub"), fs::directory_iterator{}), 1);
}

TEST(AtomicFile, UncommittedOutputLeavesNothing) {
  const fs::path dir = testing::fresh_temp_dir("atomic_abort");
  {
    AtomicOutput out(dir / "video.mp4", "test");
    EXPECT_EQ(out.temp_path().extension(), ".mp4");
    write_file_atomic(out.temp_path(), "partial", "test");
    // no commit: as if the writer threw
  }
  EXPECT_TRUE(fs::is_empty(dir));
}

TEST(AtomicFile, OutputPathThatIsAFolderIsAnError) {
  const fs::path dir = testing::fresh_temp_dir("atomic_folder");
  fs::create_directories(dir / "x.png");
  try {
    write_file_atomic(dir / "x.png", "data", "image write");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kIo);
    EXPECT_NE(std::string(e.what()).find("x.png"), std::string::npos);
  }
}

TEST(AtomicFile, MissingFileIsNotFound) {
  try {
    read_file("/nonexistent/atu/file.obj", "mesh import");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kNotFound);
    EXPECT_EQ(std::string(e.what()), "mesh import: /nonexistent/atu/file.obj: no such file");
  }
}

TEST(AtomicFile, ParentThatIsAFileIsAnError) {
  const fs::path dir = testing::fresh_temp_dir("atomic_parent");
  write_file_atomic(dir / "file", "x", "test");
  EXPECT_THROW(ensure_directory(dir / "file", "test"), Error);
}

}  // namespace
}  // namespace atu
