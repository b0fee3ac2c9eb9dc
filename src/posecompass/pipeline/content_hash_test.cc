#include "posecompass/pipeline/content_hash.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/temp_folder.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;

TEST(ContentHashTest, KnownFnvValues) {
  // Published FNV-1a 64-bit test vectors.
  EXPECT_EQ(Fnv1a64(""), 0xcbf29ce484222325ULL);
  EXPECT_EQ(Fnv1a64("a"), 0xaf63dc4c8601ec8cULL);
  EXPECT_EQ(Fnv1a64("foobar"), 0x85944171f73967e8ULL);
  EXPECT_EQ(Fnv1a64("bar", Fnv1a64("foo")), Fnv1a64("foobar"));
}

TEST(ContentHashTest, FilesAndFoldersFollowTheirContent) {
  const TempFolder dir("content_hash");
  CreateDirectories(dir / "tree" / "sub");
  WriteFileAtomic(dir / "tree" / "a.txt", "alpha");
  WriteFileAtomic(dir / "tree" / "sub" / "b.txt", "beta");
  EXPECT_EQ(HashPath(dir / "tree" / "a.txt"), HexHash(Fnv1a64("alpha")));
  const std::string before = HashPath(dir / "tree");
  EXPECT_EQ(before.size(), 16u);
  EXPECT_EQ(HashPath(dir / "tree"), before);
  WriteFileAtomic(dir / "tree" / "sub" / "b.txt", "betA");
  EXPECT_NE(HashPath(dir / "tree"), before);
  WriteFileAtomic(dir / "tree" / "sub" / "b.txt", "beta");
  EXPECT_EQ(HashPath(dir / "tree"), before);
  fs::rename(dir / "tree" / "sub" / "b.txt", dir / "tree" / "sub" / "c.txt");
  EXPECT_NE(HashPath(dir / "tree"), before);  // names count, not only bytes
  EXPECT_THROW(HashPath(dir / "missing"), InputError);
}

}  // namespace
}  // namespace posecompass
