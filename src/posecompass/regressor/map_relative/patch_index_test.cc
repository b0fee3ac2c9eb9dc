// The frame matcher's search and the patch index's files, against plain
// computations on random images: the summed-area normalised cross-correlation
// of FrameMatcher::Search is the plain per-patch one, and a patch index whose
// tensors do not fit together is refused on load.
#include "posecompass/regressor/map_relative/patch_index.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "posecompass/regressor/common/image_cache.h"
#include "posecompass/regressor/map_relative/frame_matcher.h"
#include "posecompass/synth/coordinate_maps.h"
#include "posecompass/util/error.h"

namespace posecompass::internal {
namespace {

constexpr int kWidth = 64;
constexpr int kHeight = 48;

ImageCache RandomImages(int count, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  ImageCache images;
  images.width = kWidth;
  images.height = kHeight;
  images.pixels.resize(static_cast<size_t>(count) * images.ImageBytes());
  for (std::uint8_t& byte : images.pixels) byte = static_cast<std::uint8_t>(rng() % 256);
  for (int i = 0; i < count; ++i)
    images.names.push_back(std::to_string(seed) + "/" + std::to_string(i));
  return images;
}

// Maps of `cell` px over the images, random points, about one cell in eight invalid.
std::vector<CoordinateMap> RandomMaps(int count, int cell, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> coordinate(-2.0f, 2.0f);
  std::vector<CoordinateMap> maps(static_cast<size_t>(count));
  for (CoordinateMap& map : maps) {
    map.cell = cell;
    map.cols = kWidth / cell;
    map.rows = kHeight / cell;
    for (int i = 0; i < map.cols * map.rows; ++i) {
      map.points.emplace_back(coordinate(rng), coordinate(rng), coordinate(rng));
      map.valid.push_back(rng() % 8 == 0 ? 0 : 1);
    }
  }
  return maps;
}

TEST(FrameMatcher, SearchScoreIsThePlainNccOfTheBestShift) {
  const ImageCache images = RandomImages(3, 1);
  const FrameMatcher matcher = FrameMatcher::Build(images, RandomMaps(3, FrameMatcher::kFine, 2));
  std::mt19937_64 rng(3);
  FrameMatcher::Scratch scratch;
  std::vector<float> query(FrameMatcher::kPatchValues);
  std::vector<float> candidate(FrameMatcher::kPatchValues);
  for (int trial = 0; trial < 40; ++trial) {
    const int64_t frame = trial % 3;
    const size_t source = static_cast<size_t>((trial + 1) % 3);
    // Corners anywhere, the border included (edge pixels repeated).
    const int x = static_cast<int>(rng() % (kWidth + 1));
    const int y = static_cast<int>(rng() % (kHeight + 1));
    const int centre_x = static_cast<int>(rng() % (kWidth + 1));
    const int centre_y = static_cast<int>(rng() % (kHeight + 1));
    const int reach = static_cast<int>(rng() % 5);
    FrameMatcher::CutQuery(images.image(source), kWidth, kHeight, x, y, query.data());
    const FrameMatcher::Match match =
        matcher.Search(query.data(), frame, centre_x, centre_y, reach, &scratch);
    float best = -std::numeric_limits<float>::infinity();
    for (int dy = -reach; dy <= reach; ++dy) {
      for (int dx = -reach; dx <= reach; ++dx) {
        FrameMatcher::CutQuery(images.image(static_cast<size_t>(frame)),
                               kWidth,
                               kHeight,
                               centre_x + dx,
                               centre_y + dy,
                               candidate.data());
        float dot = 0.0f;
        for (size_t k = 0; k < candidate.size(); ++k) dot += query[k] * candidate[k];
        best = std::max(best, dot);
      }
    }
    EXPECT_NEAR(match.score, best, 1e-4) << "trial " << trial;
  }
}

TEST(FrameMatcher, AQueryCutFromTheFrameMatchesItself) {
  const ImageCache images = RandomImages(2, 4);
  const FrameMatcher matcher = FrameMatcher::Build(images, RandomMaps(2, FrameMatcher::kFine, 5));
  FrameMatcher::Scratch scratch;
  std::vector<float> query(FrameMatcher::kPatchValues);
  FrameMatcher::CutQuery(images.image(1), kWidth, kHeight, 30, 20, query.data());
  const FrameMatcher::Match match = matcher.Search(query.data(), 1, 28, 23, 4, &scratch);
  EXPECT_NEAR(match.score, 1.0f, 1e-5);
  EXPECT_TRUE(match.found);
}

// A patch index's archive round trip, with one tensor replaced.
class PatchIndexFile : public ::testing::Test {
 protected:
  void SetUp() override {
    images_ = RandomImages(4, 6);
    index_ = PatchIndex::Build(
        images_, RandomMaps(4, kMapCell, 7), RandomMaps(4, FrameMatcher::kFine, 8));
    torch::serialize::OutputArchive archive;
    index_.Save(archive);
    std::ostringstream stream;
    archive.save_to(stream);
    bytes_ = stream.str();
  }

  torch::serialize::InputArchive Read(const std::string& bytes) const {
    torch::serialize::InputArchive archive;
    std::istringstream stream(bytes);
    archive.load_from(stream, torch::kCPU);
    return archive;
  }
  // The saved index with tensor `key` replaced by `value` (left out when undefined).
  std::string With(const std::string& key, const torch::Tensor& value) const {
    torch::serialize::InputArchive in = Read(bytes_);
    torch::serialize::OutputArchive out;
    for (const std::string& name : in.keys()) {
      if (name == "frame_names") {  // not a tensor
        c10::IValue names;
        in.try_read(name, names);
        if (name != key) out.write(name, names);
        continue;
      }
      torch::Tensor tensor;
      in.read(name, tensor);
      if (name != key || value.defined()) out.write(name, name == key ? value : tensor);
    }
    std::ostringstream stream;
    out.save_to(stream);
    return stream.str();
  }
  torch::Tensor Saved(const std::string& key) const {
    torch::serialize::InputArchive in = Read(bytes_);
    torch::Tensor tensor;
    in.read(key, tensor);
    return tensor.clone();
  }
  // Loading `bytes` throws one InputError line naming the file.
  void ExpectRefused(const std::string& bytes, const std::string& what) const {
    torch::serialize::InputArchive archive = Read(bytes);
    try {
      PatchIndex::Load(archive, "corrupt.pt");
      ADD_FAILURE() << what << ": accepted";
    } catch (const InputError& e) {
      const std::string message = e.what();
      EXPECT_EQ(message.rfind("corrupt.pt: ", 0), 0u) << what << ": " << message;
      EXPECT_EQ(message.find('\n'), std::string::npos) << what << ": " << message;
    }
  }

  ImageCache images_;
  PatchIndex index_;
  std::string bytes_;
};

TEST_F(PatchIndexFile, RoundTripGivesTheSameMaps) {
  torch::serialize::InputArchive archive = Read(bytes_);
  const PatchIndex loaded = PatchIndex::Load(archive, "index.pt");
  const ImageCache queries = RandomImages(2, 9);
  const std::vector<CoordinateMap> before = index_.Query(queries);
  const std::vector<CoordinateMap> after = loaded.Query(queries);
  ASSERT_EQ(before.size(), after.size());
  for (size_t i = 0; i < before.size(); ++i) EXPECT_EQ(before[i].points, after[i].points);
  // A training frame gets its kept map.
  EXPECT_EQ(index_.Query(images_)[2].points, loaded.Query(images_)[2].points);
}

// A file of before the names: its frames' pixel keys ("hashes", FNV-1a of
// the bytes) instead of their names; a training frame is told by its pixels.
TEST_F(PatchIndexFile, AFileOfBeforeTheNamesTellsFramesByPixels) {
  std::vector<int64_t> keys;
  for (size_t i = 0; i < images_.size(); ++i) {
    std::uint64_t hash = 14695981039346656037ull;
    for (size_t b = 0; b < images_.ImageBytes(); ++b) {
      hash ^= images_.image(i)[b];
      hash *= 1099511628211ull;
    }
    keys.push_back(static_cast<int64_t>(hash));
  }
  torch::serialize::InputArchive in = Read(bytes_);
  torch::serialize::OutputArchive out;
  for (const std::string& name : in.keys()) {
    if (name == "frame_names") continue;
    torch::Tensor tensor;
    in.read(name, tensor);
    out.write(name, tensor);
  }
  out.write("hashes", torch::tensor(keys, torch::kInt64));
  std::ostringstream stream;
  out.save_to(stream);
  torch::serialize::InputArchive old_file = Read(stream.str());
  const PatchIndex loaded = PatchIndex::Load(old_file, "old.pt");
  ImageCache unnamed = images_;
  unnamed.names.clear();
  // The kept map of frame 2, found by its pixels without a name.
  EXPECT_EQ(loaded.Query(unnamed)[2].points, index_.Query(images_)[2].points);
  ExpectRefused(With("frame_names", torch::Tensor()), "neither names nor keys");
}

TEST_F(PatchIndexFile, CorruptIndexIsRefused) {
  const torch::Tensor begin = Saved("frame_begin");
  const int64_t frames = begin.size(0) - 1;
  torch::Tensor late_start = begin.clone();
  late_start[0] = 1;
  ExpectRefused(With("frame_begin", late_start), "frame_begin not starting at 0");
  torch::Tensor decreasing = begin.clone();
  decreasing[1] = begin[2].item<int64_t>() + 1;
  decreasing[2] = begin[1].item<int64_t>();
  ExpectRefused(With("frame_begin", decreasing), "a decreasing frame_begin");
  ExpectRefused(With("frame_begin", begin.slice(0, 0, frames)), "frame_begin one short");
  ExpectRefused(With("frame_names", torch::Tensor()), "the frames' names missing");
  torch::Tensor cells = Saved("entry_cells");
  cells[0] = (kWidth / kMapCell) * (kHeight / kMapCell);
  ExpectRefused(With("entry_cells", cells), "an entry's cell outside the grid");
  ExpectRefused(With("size", torch::tensor({int64_t{0}, int64_t{kHeight}})), "an empty frame");
  ExpectRefused(With("size", torch::tensor({int64_t{kWidth + 8}, int64_t{kHeight}})),
                "a frame size that is not the matcher's");
  ExpectRefused(With("size", torch::tensor({int64_t{1} << 40, int64_t{kHeight}})),
                "a frame size beyond int");
  ExpectRefused(With("points", Saved("points").slice(0, 1)), "a point missing");
  ExpectRefused(With("basis", Saved("basis").slice(1, 1)), "a principal direction missing");
  ExpectRefused(With("mean", Saved("mean").view({2, -1})), "a mean of another shape");
  ExpectRefused(With("training_maps", Saved("training_maps").slice(0, 1)), "a kept map missing");
  ExpectRefused(With("fine_valid", Saved("fine_valid").slice(0, 1)), "a frame's fine points");
}

}  // namespace
}  // namespace posecompass::internal
