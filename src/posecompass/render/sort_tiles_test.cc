// The per-tile depth sort and the tile binning against plain implementations.
#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>
#include <random>

#include "posecompass/render/frame_kernels.h"

namespace posecompass::render_internal {
namespace {

// Keys drawn from `distinct` values spread over `spread` (ties and clusters).
std::vector<std::uint32_t> Keys(size_t n,
                                std::uint32_t distinct,
                                std::uint32_t base,
                                std::uint32_t spread,
                                std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::vector<std::uint32_t> values(distinct);
  for (std::uint32_t& v : values) v = base + static_cast<std::uint32_t>(rng() % spread);
  std::vector<std::uint32_t> keys(n);
  for (std::uint32_t& k : keys) k = values[rng() % distinct];
  return keys;
}

TEST(SortTileTest, MatchesAStableSortForEverySizeAndKeyShape) {
  SortScratch scratch;
  int cases = 0;
  for (size_t n : {0, 1, 2, 7, 192, 193, 1000, 5000, 60000}) {
    for (auto [distinct, spread] : {std::pair<std::uint32_t, std::uint32_t>{3, 10},
                                    {1000, 1u << 12},
                                    {100000, 1u << 24},
                                    {50, 1u << 30}}) {
      std::vector<std::uint32_t> keys = Keys(n, distinct, 0x40a00000u, spread, 7 + cases);
      std::vector<std::uint32_t> indices(n);
      std::iota(indices.begin(), indices.end(), 100u);
      std::vector<std::uint32_t> order(n);
      std::iota(order.begin(), order.end(), 0u);
      std::stable_sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) {
        return keys[a] < keys[b];
      });
      std::vector<std::uint32_t> expected_keys(n), expected_indices(n);
      for (size_t i = 0; i < n; ++i) {
        expected_keys[i] = keys[order[i]];
        expected_indices[i] = indices[order[i]];
      }
      SortTile(keys.data(), indices.data(), n, scratch);
      EXPECT_EQ(keys, expected_keys) << n << " keys, " << distinct << " distinct";
      EXPECT_EQ(indices, expected_indices) << n << " keys, " << distinct << " distinct";
      ++cases;
    }
  }
}

TEST(BinTilesTest, ListsHoldEveryOverlappingGaussianInIndexOrder) {
  const TileGrid grid = MakeTileGrid(100, 70, 16, 16);  // 7 x 5 tiles, partial edges
  constexpr size_t kChunk = 64;
  const size_t chunks = 5;
  std::mt19937 rng(3);
  std::vector<TileRange> ranges(chunks * kChunk);
  std::vector<std::uint32_t> keys(chunks * kChunk), counts(chunks);
  for (size_t c = 0; c < chunks; ++c) {
    counts[c] = static_cast<std::uint32_t>(rng() % (kChunk + 1));
    for (size_t j = 0; j < counts[c]; ++j) {
      const std::uint16_t x0 = static_cast<std::uint16_t>(rng() % 7);
      const std::uint16_t y0 = static_cast<std::uint16_t>(rng() % 5);
      ranges[c * kChunk + j] = {
          x0,
          static_cast<std::uint16_t>(std::min<unsigned>(6u, x0 + static_cast<unsigned>(rng() % 3))),
          y0,
          static_cast<std::uint16_t>(
              std::min<unsigned>(4u, y0 + static_cast<unsigned>(rng() % 2)))};
      keys[c * kChunk + j] = static_cast<std::uint32_t>(rng());
    }
  }
  for (bool parallel : {false, true}) {
    TileBins bins;
    const size_t total =
        BinTiles(grid, ranges.data(), keys.data(), counts.data(), chunks, kChunk, parallel, &bins);
    size_t expected_total = 0;
    for (int t = 0; t < grid.tiles(); ++t) {
      const int tx = t % grid.tiles_x, ty = t / grid.tiles_x;
      std::vector<std::uint32_t> expected;
      for (size_t c = 0; c < chunks; ++c) {
        for (size_t j = 0; j < counts[c]; ++j) {
          const TileRange& r = ranges[c * kChunk + j];
          if (tx >= r.x0 && tx <= r.x1 && ty >= r.y0 && ty <= r.y1) {
            expected.push_back(static_cast<std::uint32_t>(c * kChunk + j));
          }
        }
      }
      const std::vector<std::uint32_t> got(bins.indices.begin() + bins.offsets[t],
                                           bins.indices.begin() + bins.offsets[t + 1]);
      EXPECT_EQ(got, expected) << "tile " << t;
      for (size_t e = bins.offsets[t]; e < bins.offsets[t + 1]; ++e) {
        EXPECT_EQ(bins.keys[e], keys[bins.indices[e]]);
      }
      expected_total += expected.size();
    }
    EXPECT_EQ(total, expected_total);
  }
}

}  // namespace
}  // namespace posecompass::render_internal
