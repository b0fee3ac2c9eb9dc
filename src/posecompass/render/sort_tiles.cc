// Depth sort (LSD radix on the float bits of view z) and tile bucketing.
#include <array>
#include <cstring>
#include <utility>

#include "posecompass/render/frame_kernels.h"

namespace posecompass::render_internal {
namespace {

constexpr int kDigitBits = 11;
constexpr int kBuckets = 1 << kDigitBits;
constexpr int kPasses = 3;  // 11 + 11 + 10 bits

}  // namespace

SortedView RadixSortPairs(std::uint32_t* keys,
                          std::uint32_t* values,
                          std::uint32_t* keys_temp,
                          std::uint32_t* values_temp,
                          size_t n) {
  std::array<std::array<size_t, kBuckets>, kPasses> histogram{};
  for (size_t i = 0; i < n; ++i) {
    const std::uint32_t key = keys[i];
    for (int p = 0; p < kPasses; ++p) ++histogram[p][(key >> (p * kDigitBits)) & (kBuckets - 1)];
  }
  std::uint32_t* from_keys = keys;
  std::uint32_t* from_values = values;
  std::uint32_t* to_keys = keys_temp;
  std::uint32_t* to_values = values_temp;
  for (int p = 0; p < kPasses; ++p) {
    const int shift = p * kDigitBits;
    std::array<size_t, kBuckets>& counts = histogram[p];
    // A digit shared by every key leaves the order as it is.
    if (n == 0 || counts[(from_keys[0] >> shift) & (kBuckets - 1)] == n) continue;
    size_t offset = 0;
    for (size_t& count : counts) {
      const size_t c = count;
      count = offset;
      offset += c;
    }
    for (size_t i = 0; i < n; ++i) {
      const std::uint32_t key = from_keys[i];
      const size_t slot = counts[(key >> shift) & (kBuckets - 1)]++;
      to_keys[slot] = key;
      to_values[slot] = from_values[i];
    }
    std::swap(from_keys, to_keys);
    std::swap(from_values, to_values);
  }
  return {from_keys, from_values};
}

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

size_t BuildTileLists(const TileGrid& grid,
                      const ProjectedGaussian* sorted,
                      size_t n,
                      std::vector<size_t>* offsets,
                      std::vector<std::uint32_t>* entries) {
  const size_t tiles = static_cast<size_t>(grid.tiles());
  offsets->assign(tiles + 1, 0);
  size_t* const count = offsets->data() + 1;
  for (size_t i = 0; i < n; ++i) {
    const ProjectedGaussian& g = sorted[i];
    const int tx0 = g.x_min / grid.tile_width, tx1 = g.x_max / grid.tile_width;
    const int ty0 = g.y_min / grid.tile_height, ty1 = g.y_max / grid.tile_height;
    for (int ty = ty0; ty <= ty1; ++ty) {
      for (int tx = tx0; tx <= tx1; ++tx) ++count[ty * grid.tiles_x + tx];
    }
  }
  for (size_t t = 0; t < tiles; ++t) count[t] += (*offsets)[t];
  const size_t total = (*offsets)[tiles];
  if (entries->size() < total) entries->resize(total);
  // Fill from the back so each tile's cursor ends at its start.
  std::uint32_t* const out = entries->data();
  std::vector<size_t>& cursor = *offsets;
  for (size_t i = n; i-- > 0;) {
    const ProjectedGaussian& g = sorted[i];
    const int tx0 = g.x_min / grid.tile_width, tx1 = g.x_max / grid.tile_width;
    const int ty0 = g.y_min / grid.tile_height, ty1 = g.y_max / grid.tile_height;
    for (int ty = ty0; ty <= ty1; ++ty) {
      for (int tx = tx0; tx <= tx1; ++tx) {
        out[--cursor[static_cast<size_t>(ty * grid.tiles_x + tx) + 1]] = static_cast<std::uint32_t>(i);
      }
    }
  }
  // cursor[t + 1] now holds the start of tile t; shift back into offsets.
  for (size_t t = 0; t < tiles; ++t) cursor[t] = cursor[t + 1];
  cursor[tiles] = total;
  return total;
}

}  // namespace posecompass::render_internal
