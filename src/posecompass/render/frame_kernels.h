// Internals of the renderer shared by its stages: the per-frame camera, the
// projected Gaussian record, the tile grid and the kernel entry points, each
// instantiated for every lane width (simd.h).
#pragma once

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <cstddef>
#include <cstdint>
#include <vector>

#include "posecompass/geometry/camera.h"
#include "posecompass/geometry/pose.h"
#include "posecompass/image/image.h"
#include "posecompass/render/prepared_scene.h"
#include "posecompass/render/renderer.h"

namespace posecompass::render_internal {

// The per-frame camera in float, as the kernels read it.
struct FrameCamera {
  float rotation[9];       // cam_from_world rotation, row-major
  float translation[3];    // cam_from_world translation
  float centre[3];         // camera centre in the scene frame
  float fx, fy, cx, cy;    // pixels
  float limit_x, limit_y;  // |x/z| and |y/z| clamp of the Jacobian: 1.3 W / (2 fx), 1.3 H / (2 fy)
  float near_plane;        // view-space z culling threshold
  int width, height;       // image size, pixels
};

FrameCamera MakeFrameCamera(const Pose& world_from_cam,
                            const Intrinsics& camera,
                            double near_plane);

// One Gaussian after projection: everything the blend reads, one cache line.
struct alignas(64) ProjectedGaussian {
  float mean_x, mean_y;  // pixels
  // power = conic_a dx^2 + conic_b dx dy + conic_c dy^2 with d = mean - pixel
  // centre: -1/2 d^T Sigma2d^-1 d with the -1/2 folded in.
  float conic_a, conic_b, conic_c;
  float opacity;
  // Pixels with power below this cannot reach alpha 1/255 (ln(1/(255 o)) less
  // a margin); the blend skips the exponential for them.
  float min_power;
  float color[3];                           // SH colour, max(0, sum + 0.5)
  float depth;                              // view-space z
  std::int32_t x_min, x_max, y_min, y_max;  // inclusive pixel box, clipped to the image
  float unused;
};
static_assert(sizeof(ProjectedGaussian) == 64);

// Gaussians per projection chunk (a multiple of PreparedScene::kPadding): the
// unit of parallel work, fixed so that compaction order never depends on threads.
inline constexpr size_t kProjectChunk = 1024;

struct TileGrid {
  int width = 0, height = 0;            // image, pixels
  int tile_width = 0, tile_height = 0;  // pixels
  int tiles_x = 0, tiles_y = 0;
  int tiles() const { return tiles_x * tiles_y; }
};
TileGrid MakeTileGrid(int width, int height, int tile_width, int tile_height);

// Per-thread blend state of one tile.
struct TileScratch {
  std::vector<float> state;          // [5, blocks, lanes]: T, R, G, B, D
  std::vector<std::uint32_t> done;   // [blocks] bit masks of lanes that stopped
  std::vector<float> pixel_x;        // [block columns, lanes] pixel centres
  std::vector<float> pixel_y;        // [block rows, lanes]
  std::vector<std::int32_t> column;  // [block columns, lanes] pixel indices
  std::vector<std::int32_t> row;     // [block rows, lanes]
  size_t Bytes() const;
};

// Projects prepared Gaussians [begin, end) (multiples of the lane width) and
// writes the visible ones, in index order, to `out`; returns how many.
using ProjectFn = size_t (*)(const PreparedScene& scene,
                             const FrameCamera& camera,
                             size_t begin,
                             size_t end,
                             ProjectedGaussian* out);

// Blends tile `tile` from its `count` Gaussians, records[indices[0..count)]
// in front-to-back order, and writes its pixels of the three images; returns
// the blend count.
using BlendFn = std::uint64_t (*)(const TileGrid& grid,
                                  int tile,
                                  const ProjectedGaussian* records,
                                  const std::uint32_t* indices,
                                  size_t count,
                                  const float background[3],
                                  TileScratch& scratch,
                                  Image* rgb,
                                  Image* alpha,
                                  Image* depth);

// The kernels of an available level (kBest resolved by the caller).
ProjectFn ProjectKernel(SimdLevel level);
BlendFn BlendKernel(SimdLevel level);

// Inclusive ranges of tile columns and rows a Gaussian's box touches.
struct TileRange {
  std::uint16_t x0, x1, y0, y1;
};
// Writes the tile range of records [0, n).
void ComputeTileRanges(const TileGrid& grid,
                       const ProjectedGaussian* records,
                       size_t n,
                       TileRange* ranges);

// The per-tile lists of one frame: tile t holds entries [offsets[t],
// offsets[t + 1]) of `keys` (depth bits) and `indices` (positions in the
// projected records); after SortTile they are front to back.
struct TileBins {
  std::vector<size_t> offsets;         // [tiles + 1]
  std::vector<std::uint32_t> cursors;  // [segments, tiles] scratch
  std::vector<std::uint32_t> keys;     // [entries]
  std::vector<std::uint32_t> indices;  // [entries]
  size_t Bytes() const;
};

// Bins the visible Gaussians into tiles in index order. Chunk c holds
// chunk_counts[c] Gaussians at positions c * chunk_size + j, with their tile
// ranges and depth keys at the same positions. Chunks are grouped into
// segments (a number that depends only on the chunk count), counted and
// filled in parallel when `parallel`: the lists never depend on threads.
// Returns the entry count.
size_t BinTiles(const TileGrid& grid,
                const TileRange* ranges,
                const std::uint32_t* depth_keys,
                const std::uint32_t* chunk_counts,
                size_t chunks,
                size_t chunk_size,
                bool parallel,
                TileBins* bins);

// Per-thread buffers of SortTile.
struct SortScratch {
  std::vector<std::uint64_t> pairs;
  std::vector<std::uint32_t> keys, indices;  // radix temporaries
  size_t Bytes() const;
};

// Sorts one tile's list (n entries, in ascending index order) by depth key,
// ties by index: front to back.
void SortTile(std::uint32_t* keys, std::uint32_t* indices, size_t n, SortScratch& scratch);

// Runs body(i) for i in [0, n): in parallel (TBB, inside the caller's arena)
// or in order.
template <class Body>
void ForEach(size_t n, bool parallel, const Body& body) {
  if (!parallel || n <= 1) {
    for (size_t i = 0; i < n; ++i) body(i);
    return;
  }
  tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 1), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t i = r.begin(); i != r.end(); ++i) body(i);
  });
}

}  // namespace posecompass::render_internal
