// Which training frame a query is: by name, or by pixels in files of before
// the names.
#include "posecompass/regressor/map_relative/frame_set.h"

#include <gtest/gtest.h>

#include <sstream>

#include "posecompass/util/error.h"

namespace posecompass::internal {
namespace {

// `count` 8x8 images, image i filled with byte `values[i]`, named `names[i]` (when given).
ImageCache Filled(const std::vector<std::uint8_t>& values, const std::vector<std::string>& names) {
  ImageCache images;
  images.width = 8;
  images.height = 8;
  for (const std::uint8_t value : values) {
    images.pixels.insert(images.pixels.end(), images.ImageBytes(), value);
  }
  images.names = names;
  return images;
}

CoordinateMap OneCellMap(float x) {
  CoordinateMap map;
  map.cols = 1;
  map.rows = 1;
  map.points = {Eigen::Vector3f(x, 0, 0)};
  map.valid = {1};
  return map;
}

TEST(FrameSet, IdenticalPixelsWithDifferentNamesAreDifferentFrames) {
  FrameSet set = FrameSet::Of(Filled({7, 7}, {"seq-01/a.png", "seq-01/b.png"}));
  set.KeepMaps({OneCellMap(1), OneCellMap(2)});
  const ImageCache queries = Filled({7, 7, 7}, {"seq-01/b.png", "seq-01/a.png", "seq-02/a.png"});
  EXPECT_EQ(set.Find(queries, 0), 1);
  EXPECT_EQ(set.Find(queries, 1), 0);
  EXPECT_EQ(set.Find(queries, 2), -1);  // the same pixels, another frame
  // A training frame asked for by name gets its kept map, whatever its pixels.
  const ImageCache other_pixels = Filled({200}, {"seq-01/b.png"});
  CoordinateMap map = OneCellMap(0);
  set.CopyMap(set.Find(other_pixels, 0), &map);
  EXPECT_EQ(map.points[0].x(), 2.0f);
}

TEST(FrameSet, AQueryWithoutANameIsNoTrainingFrame) {
  const FrameSet set = FrameSet::Of(Filled({7, 9}, {"a", "b"}));
  EXPECT_EQ(set.Find(Filled({7}, {}), 0), -1);    // a cache without names
  EXPECT_EQ(set.Find(Filled({9}, {""}), 0), -1);  // an empty name
  // Unnamed training frames are never found either.
  const FrameSet unnamed = FrameSet::Of(Filled({7, 9}, {}));
  EXPECT_EQ(unnamed.size(), 2);
  EXPECT_EQ(unnamed.Find(Filled({7}, {}), 0), -1);
  EXPECT_EQ(unnamed.Find(Filled({7}, {""}), 0), -1);
}

TEST(FrameSet, FilesOfBeforeTheNamesTellFramesByTheirPixels) {
  const ImageCache frames = Filled({3, 4}, {});
  const FrameSet set = FrameSet::OfPixels(frames.pixels.data(), 2, frames.width, frames.height);
  EXPECT_TRUE(set.by_pixels());
  EXPECT_EQ(set.Find(Filled({4}, {"any name"}), 0), 1);
  EXPECT_EQ(set.Find(Filled({3}, {}), 0), 0);
  EXPECT_EQ(set.Find(Filled({5}, {"a"}), 0), -1);
  const FrameSet keys = FrameSet::FromPixelKeys(set.pixel_keys(), frames.width, frames.height);
  EXPECT_EQ(keys.Find(Filled({4}, {}), 0), 1);
}

TEST(FrameSet, NamesRoundTripThroughAnArchive) {
  const FrameSet set = FrameSet::Named({"x/1.png", "x/2.png"});
  torch::serialize::OutputArchive out;
  set.WriteNames(out);
  std::ostringstream stream;
  out.save_to(stream);
  torch::serialize::InputArchive in;
  std::istringstream read(stream.str());
  in.load_from(read, torch::kCPU);
  std::vector<std::string> names;
  ASSERT_TRUE(FrameSet::ReadNames(in, "model.pt", 2, &names));
  EXPECT_EQ(names, set.names());
  EXPECT_THROW(FrameSet::ReadNames(in, "model.pt", 3, &names), InputError);
  torch::serialize::InputArchive empty;
  EXPECT_FALSE(FrameSet::ReadNames(empty, "model.pt", 2, &names));
}

}  // namespace
}  // namespace posecompass::internal
