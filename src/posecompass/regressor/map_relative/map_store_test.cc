// The stored maps of a map-relative baseline: written and read back, and refusal of
// truncated or corrupt files with one line naming the file.
#include "posecompass/regressor/map_relative/map_store.h"

#include <gtest/gtest.h>

#include <string>

#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/temp_folder.h"

namespace posecompass {
namespace {

StoredMaps Part(const std::string& prefix, int count) {
  StoredMaps part;
  for (int i = 0; i < count; ++i) {
    part.names.push_back(prefix + std::to_string(i));
    CoordinateMap map;
    map.cols = 3;
    map.rows = 2;
    for (int c = 0; c < 6; ++c) {
      map.points.emplace_back(0.5f * c, -1.0f * i, 1e-7f * c);
      map.valid.push_back(c % 4 == 0 ? 0 : 1);
    }
    part.maps.push_back(map);
    PnpResult start;
    start.found = i % 2 == 0;
    start.world_from_cam.translation = Eigen::Vector3d(0.1 * i, 1.0 / 3.0, -2);
    start.world_from_cam.rotation = Eigen::Quaterniond(0.5, 0.5, -0.5, 0.5);
    start.inliers = 10 + i;
    start.correspondences = 40;
    part.starts.push_back(start);
  }
  return part;
}

void ExpectSame(const StoredMaps& a, const StoredMaps& b) {
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(a.names, b.names);
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a.maps[i].cols, b.maps[i].cols);
    EXPECT_EQ(a.maps[i].rows, b.maps[i].rows);
    EXPECT_EQ(a.maps[i].cell, b.maps[i].cell);
    EXPECT_EQ(a.maps[i].points, b.maps[i].points);
    EXPECT_EQ(a.maps[i].valid, b.maps[i].valid);
    EXPECT_EQ(a.starts[i].found, b.starts[i].found);
    EXPECT_EQ(a.starts[i].world_from_cam.translation, b.starts[i].world_from_cam.translation);
    EXPECT_EQ(a.starts[i].world_from_cam.rotation.coeffs(),
              b.starts[i].world_from_cam.rotation.coeffs());
    EXPECT_EQ(a.starts[i].inliers, b.starts[i].inliers);
    EXPECT_EQ(a.starts[i].correspondences, b.starts[i].correspondences);
  }
}

TEST(MapStore, RoundTripsEveryBitAndSelectsByName) {
  const TempFolder folder("map_store");
  MapStore store;
  store.train = Part("seq-01/frame-", 3);
  store.test = Part("seq-02/frame-", 2);
  WriteMapStore(folder / "maps.bin", store);
  const MapStore read = ReadMapStore(folder / "maps.bin");
  ExpectSame(read.train, store.train);
  ExpectSame(read.test, store.test);
  const StoredMaps some = read.train.Select({"seq-01/frame-2", "seq-01/frame-0"}, "maps.bin");
  ASSERT_EQ(some.size(), 2u);
  EXPECT_EQ(some.names[0], "seq-01/frame-2");
  EXPECT_EQ(some.maps[0].points, store.train.maps[2].points);
  EXPECT_EQ(some.starts[1].inliers, store.train.starts[0].inliers);
  EXPECT_THROW(read.train.Select({"seq-02/frame-0"}, "maps.bin"), InputError);
}

TEST(MapStore, RefusesRepeatedNamesAndCountsThatDisagree) {
  const TempFolder folder("map_store_bad");
  MapStore store;
  store.train = Part("a", 2);
  store.train.names[1] = store.train.names[0];
  EXPECT_THROW(WriteMapStore(folder / "maps.bin", store), InputError);
  store.train = Part("a", 2);
  store.train.starts.pop_back();
  EXPECT_THROW(WriteMapStore(folder / "maps.bin", store), InputError);
  EXPECT_FALSE(std::filesystem::exists(folder / "maps.bin"));
}

TEST(MapStore, RefusesATruncatedOrCorruptFileNamingIt) {
  const TempFolder folder("map_store_corrupt");
  MapStore store;
  store.train = Part("train/", 2);
  store.test = Part("test/", 1);
  const auto path = folder / "maps.bin";
  WriteMapStore(path, store);
  const std::string bytes = ReadTextFile(path);
  const auto expect_refused = [&](const std::string& contents, const char* what) {
    WriteFileAtomic(path, contents);
    try {
      ReadMapStore(path);
      ADD_FAILURE() << what << ": accepted";
    } catch (const InputError& e) {
      const std::string message = e.what();
      EXPECT_EQ(message.rfind(path.string() + ": ", 0), 0u) << what << ": " << message;
      EXPECT_EQ(message.find('\n'), std::string::npos) << what << ": " << message;
    }
  };
  expect_refused(bytes.substr(0, bytes.size() - 1), "one byte short");
  expect_refused(bytes.substr(0, bytes.size() / 2), "half the file");
  expect_refused("", "an empty file");
  expect_refused(bytes + "x", "a byte more");
  for (const size_t at : {size_t{9}, size_t{20}, bytes.size() / 2, bytes.size() - 3}) {
    std::string flipped = bytes;
    flipped[at] = static_cast<char>(flipped[at] ^ 0x10);
    expect_refused(flipped, "a flipped byte");
  }
  WriteFileAtomic(path, bytes);  // the original reads again
  EXPECT_EQ(ReadMapStore(path).train.size(), 2u);
  EXPECT_THROW(ReadMapStore(folder / "missing.bin"), InputError);
}

}  // namespace
}  // namespace posecompass
