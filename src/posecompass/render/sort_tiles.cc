// Tile binning by counting, and the per-tile depth sort.
//
// Gaussians are bucketed into tiles in index order, then each tile's list is
// sorted by the float bits of view z (positive floats order as unsigned
// integers) with ties left in index order. Sorting per tile instead of once
// globally keeps every sort cache-resident and lets tiles sort in parallel.
#include <algorithm>
#include <array>
#include <cstring>
#include <utility>

#include "posecompass/render/frame_kernels.h"

namespace posecompass::render_internal {
namespace {

// x / d for 0 <= x < 2^16 and 1 <= d <= 256 by one multiply: with
// m = ceil(2^32 / d) the error x (m - 2^32/d) / 2^32 < 2^-16 never crosses the
// next multiple of 1/d.
struct SmallDivider {
  explicit SmallDivider(int d) : multiplier(((std::uint64_t{1} << 32) + d - 1) / d) {}
  int operator()(int x) const {
    return static_cast<int>((static_cast<std::uint64_t>(x) * multiplier) >> 32);
  }
  std::uint64_t multiplier;
};

constexpr size_t kMaxSegments = 64;

// Lists this short sort as 64-bit (key, index) words: all distinct, so any
// sort gives the same order.
constexpr size_t kSmallList = 192;

constexpr int kDigitBits = 11;
constexpr std::uint32_t kBuckets = 1u << kDigitBits;
constexpr int kMaxPasses = 3;

// Stable LSD radix sort of (keys, indices) by keys; the result ends in the
// input arrays. Only the digits below the highest bit in which the keys differ
// are sorted on (depths within a tile share their top bits).
void RadixSort(std::uint32_t* keys, std::uint32_t* indices, size_t n, SortScratch& scratch) {
  std::uint32_t differ = 0;
  for (size_t i = 1; i < n; ++i) differ |= keys[i] ^ keys[0];
  if (differ == 0) return;
  const int bits = 32 - __builtin_clz(differ);
  const int passes = (bits + kDigitBits - 1) / kDigitBits;
  std::array<std::array<std::uint32_t, kBuckets>, kMaxPasses> histogram;
  for (int p = 0; p < passes; ++p) histogram[p].fill(0);
  for (size_t i = 0; i < n; ++i) {
    const std::uint32_t key = keys[i];
    for (int p = 0; p < passes; ++p) ++histogram[p][(key >> (p * kDigitBits)) & (kBuckets - 1)];
  }
  if (scratch.keys.size() < n) {
    scratch.keys.resize(n);
    scratch.indices.resize(n);
  }
  std::uint32_t* from_keys = keys;
  std::uint32_t* from_indices = indices;
  std::uint32_t* to_keys = scratch.keys.data();
  std::uint32_t* to_indices = scratch.indices.data();
  for (int p = 0; p < passes; ++p) {
    const int shift = p * kDigitBits;
    std::array<std::uint32_t, kBuckets>& cursor = histogram[p];
    // A digit shared by every key leaves the order as it is.
    if (cursor[(from_keys[0] >> shift) & (kBuckets - 1)] == n) continue;
    std::uint32_t offset = 0;
    for (std::uint32_t& c : cursor) offset += std::exchange(c, offset);
    for (size_t i = 0; i < n; ++i) {
      const std::uint32_t key = from_keys[i];
      const std::uint32_t slot = cursor[(key >> shift) & (kBuckets - 1)]++;
      to_keys[slot] = key;
      to_indices[slot] = from_indices[i];
    }
    std::swap(from_keys, to_keys);
    std::swap(from_indices, to_indices);
  }
  if (from_keys != keys) {
    std::memcpy(keys, from_keys, n * sizeof(std::uint32_t));
    std::memcpy(indices, from_indices, n * sizeof(std::uint32_t));
  }
}

// Sorts by (key, index) packed in 64-bit words: all distinct, so any sort
// gives the same order.
void SortPairs(std::uint32_t* keys, std::uint32_t* indices, size_t n, SortScratch& scratch) {
  if (scratch.pairs.size() < n) scratch.pairs.resize(n);
  std::uint64_t* const pairs = scratch.pairs.data();
  for (size_t i = 0; i < n; ++i) pairs[i] = (std::uint64_t{keys[i]} << 32) | indices[i];
  std::sort(pairs, pairs + n);
  for (size_t i = 0; i < n; ++i) {
    keys[i] = static_cast<std::uint32_t>(pairs[i] >> 32);
    indices[i] = static_cast<std::uint32_t>(pairs[i]);
  }
}

}  // namespace

TileGrid MakeTileGrid(int width, int height, int tile_width, int tile_height) {
  TileGrid grid;
  grid.width = width;
  grid.height = height;
  grid.tile_width = tile_width;
  grid.tile_height = tile_height;
  grid.tiles_x = (width + tile_width - 1) / tile_width;
  grid.tiles_y = (height + tile_height - 1) / tile_height;
  return grid;
}

void ComputeTileRanges(const TileGrid& grid,
                       const ProjectedGaussian* records,
                       size_t n,
                       TileRange* ranges) {
  const SmallDivider by_width(grid.tile_width), by_height(grid.tile_height);
  for (size_t i = 0; i < n; ++i) {
    const ProjectedGaussian& g = records[i];
    ranges[i] = {static_cast<std::uint16_t>(by_width(g.x_min)),
                 static_cast<std::uint16_t>(by_width(g.x_max)),
                 static_cast<std::uint16_t>(by_height(g.y_min)),
                 static_cast<std::uint16_t>(by_height(g.y_max))};
  }
}

size_t TileBins::Bytes() const {
  return offsets.capacity() * sizeof(size_t) +
         (cursors.capacity() + keys.capacity() + indices.capacity()) * sizeof(std::uint32_t);
}

size_t SortScratch::Bytes() const {
  return pairs.capacity() * sizeof(std::uint64_t) +
         (keys.capacity() + indices.capacity()) * sizeof(std::uint32_t);
}

size_t BinTiles(const TileGrid& grid,
                const TileRange* ranges,
                const std::uint32_t* depth_keys,
                const std::uint32_t* chunk_counts,
                size_t chunks,
                size_t chunk_size,
                bool parallel,
                TileBins* bins) {
  const size_t tiles = static_cast<size_t>(grid.tiles());
  const size_t segments = std::min(std::max<size_t>(chunks, 1), kMaxSegments);
  const size_t chunks_per_segment = (chunks + segments - 1) / segments;
  bins->cursors.assign(segments * tiles, 0);

  // Calls body(position) for every visible Gaussian of segment s, in order.
  const auto for_each_in_segment = [&](size_t s, const auto& body) {
    const size_t chunk_end = std::min(chunks, (s + 1) * chunks_per_segment);
    for (size_t c = s * chunks_per_segment; c < chunk_end; ++c) {
      const size_t end = c * chunk_size + chunk_counts[c];
      for (size_t i = c * chunk_size; i < end; ++i) body(i);
    }
  };

  ForEach(segments, parallel, [&](size_t s) {
    std::uint32_t* const count = bins->cursors.data() + s * tiles;
    for_each_in_segment(s, [&](size_t i) {
      const TileRange& r = ranges[i];
      if (r.x0 == r.x1 && r.y0 == r.y1) {  // most Gaussians: one tile
        ++count[static_cast<size_t>(r.y0) * grid.tiles_x + r.x0];
        return;
      }
      for (int ty = r.y0; ty <= r.y1; ++ty) {
        std::uint32_t* const row = count + static_cast<size_t>(ty) * grid.tiles_x;
        for (int tx = r.x0; tx <= r.x1; ++tx) ++row[tx];
      }
    });
  });
  // Tile-major, segment-minor prefix sums: segment s of tile t starts where
  // segment s-1 ends, so every tile list is in index order.
  bins->offsets.resize(tiles + 1);
  size_t total = 0;
  for (size_t t = 0; t < tiles; ++t) {
    bins->offsets[t] = total;
    for (size_t s = 0; s < segments; ++s) {
      const std::uint32_t count = bins->cursors[s * tiles + t];
      bins->cursors[s * tiles + t] = static_cast<std::uint32_t>(total);
      total += count;
    }
  }
  bins->offsets[tiles] = total;
  if (bins->indices.size() < total) {
    bins->indices.resize(total);
    bins->keys.resize(total);
  }

  ForEach(segments, parallel, [&](size_t s) {
    std::uint32_t* const cursor = bins->cursors.data() + s * tiles;
    std::uint32_t* const keys = bins->keys.data();
    std::uint32_t* const indices = bins->indices.data();
    for_each_in_segment(s, [&](size_t i) {
      const TileRange& r = ranges[i];
      const std::uint32_t key = depth_keys[i];
      if (r.x0 == r.x1 && r.y0 == r.y1) {
        const std::uint32_t slot = cursor[static_cast<size_t>(r.y0) * grid.tiles_x + r.x0]++;
        keys[slot] = key;
        indices[slot] = static_cast<std::uint32_t>(i);
        return;
      }
      for (int ty = r.y0; ty <= r.y1; ++ty) {
        std::uint32_t* const row = cursor + static_cast<size_t>(ty) * grid.tiles_x;
        for (int tx = r.x0; tx <= r.x1; ++tx) {
          const std::uint32_t slot = row[tx]++;
          keys[slot] = key;
          indices[slot] = static_cast<std::uint32_t>(i);
        }
      }
    });
  });
  return total;
}

void SortTile(std::uint32_t* keys, std::uint32_t* indices, size_t n, SortScratch& scratch) {
  if (n < 2) return;
  if (n > kSmallList) {
    RadixSort(keys, indices, n, scratch);
  } else {
    SortPairs(keys, indices, n, scratch);
  }
}

}  // namespace posecompass::render_internal
