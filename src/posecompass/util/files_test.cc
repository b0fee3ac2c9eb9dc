#include "posecompass/util/files.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "posecompass/util/error.h"
#include "posecompass/util/temp_folder.h"

namespace posecompass {
namespace {

TEST(Files, SplitHelpers) {
  const auto lines = SplitLines("a\r\nb\n\nc");
  ASSERT_EQ(lines.size(), 4u);
  EXPECT_EQ(lines[0], "a");
  EXPECT_EQ(lines[2], "");
  EXPECT_EQ(SplitFields("a,,b", ',').size(), 3u);
  const auto words = SplitWhitespace("  1.0\t2 3 \t");
  ASSERT_EQ(words.size(), 3u);
  EXPECT_EQ(words[1], "2");
}

TEST(Files, MissingFileNamesThePath) {
  try {
    ReadTextFile("/nonexistent/file.txt");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/file.txt"), std::string::npos);
  }
}

TEST(Files, AtomicWriteLeavesOldFileOnFailure) {
  const TempFolder dir("files_test");
  const auto path = dir / "out.txt";
  WriteFileAtomic(path, "first");
  EXPECT_EQ(ReadTextFile(path), "first");
  try {
    AtomicFile file(path);
    std::ofstream(file.temp_path()) << "half";
    throw std::runtime_error("interrupted");
  } catch (const std::runtime_error&) {
  }
  EXPECT_EQ(ReadTextFile(path), "first");
  int entries = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir.path())) {
    (void)entry;
    ++entries;
  }
  EXPECT_EQ(entries, 1);  // no temporary left behind
  WriteFileAtomic(path, "second");
  EXPECT_EQ(ReadTextFile(path), "second");
}

TEST(TempFolder, IsFreshPerObjectAndRemovedAfterwards) {
  std::filesystem::path kept;
  {
    const TempFolder a("files_test");
    const TempFolder b("files_test");
    EXPECT_NE(a.path(), b.path());
    EXPECT_TRUE(std::filesystem::is_directory(a.path()));
    EXPECT_TRUE(std::filesystem::is_empty(a.path()));
    WriteFileAtomic(a / "sub.txt", "x");
    kept = a.path();
  }
  EXPECT_FALSE(std::filesystem::exists(kept));
}

TEST(Files, AtomicWriteIntoMissingFolderFails) {
  EXPECT_THROW(WriteFileAtomic("/nonexistent/dir/out.txt", "x"), InputError);
}

}  // namespace
}  // namespace posecompass
