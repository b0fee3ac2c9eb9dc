// Internals of the renderer shared by its stages: the per-frame camera, the
// projected Gaussian record, the tile grid and the kernel entry points, each
// instantiated for every lane width (simd.h).
#pragma once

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
  float rotation[9];      // cam_from_world rotation, row-major
  float translation[3];   // cam_from_world translation
  float centre[3];        // camera centre in the scene frame
  float fx, fy, cx, cy;   // pixels
  float limit_x, limit_y; // |x/z| and |y/z| clamp of the Jacobian: 1.3 W / (2 fx), 1.3 H / (2 fy)
  float near_plane;       // view-space z culling threshold
  int width, height;      // image size, pixels
};

FrameCamera MakeFrameCamera(const Pose& world_from_cam, const Intrinsics& camera, double near_plane);

// One Gaussian after projection: everything the blend reads, one cache line.
struct alignas(64) ProjectedGaussian {
  float mean_x, mean_y;   // pixels
  // power = conic_a dx^2 + conic_b dx dy + conic_c dy^2 with d = mean - pixel
  // centre: -1/2 d^T Sigma2d^-1 d with the -1/2 folded in.
  float conic_a, conic_b, conic_c;
  float opacity;
  // Pixels with power below this cannot reach alpha 1/255 (ln(1/(255 o)) less
  // a margin); the blend skips the exponential for them.
  float min_power;
  float color[3];         // SH colour, max(0, sum + 0.5)
  float depth;            // view-space z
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
  std::vector<float> state;          // [5, groups, lanes]: T, R, G, B, D
  std::vector<std::uint32_t> done;   // [groups] lane bit masks
  std::vector<int> row_alive;        // [tile rows] pixels still blending
  std::vector<float> pixel_x;        // [groups per row, lanes] pixel centres
  size_t Bytes() const;
};

// Projects prepared Gaussians [begin, end) (multiples of the lane width) and
// writes the visible ones, in index order, to `out`; returns how many.
using ProjectFn = size_t (*)(const PreparedScene& scene,
                             const FrameCamera& camera,
                             size_t begin,
                             size_t end,
                             ProjectedGaussian* out);

// Blends tile `tile` from its depth-ordered list `entries` (indices into
// `sorted`) and writes its pixels of the three images; returns the blend count.
using BlendFn = std::uint64_t (*)(const TileGrid& grid,
                                  int tile,
                                  const ProjectedGaussian* sorted,
                                  const std::uint32_t* entries,
                                  size_t count,
                                  const float background[3],
                                  TileScratch& scratch,
                                  Image* rgb,
                                  Image* alpha,
                                  Image* depth);

// The kernels of an available level (kBest resolved by the caller).
ProjectFn ProjectKernel(SimdLevel level);
BlendFn BlendKernel(SimdLevel level);

// Stable LSD radix sort of `values` by 32-bit `keys`, n entries; the temporaries
// must hold n entries. Returns the arrays holding the sorted keys and values
// (either the inputs or the temporaries).
struct SortedView {
  const std::uint32_t* keys;
  const std::uint32_t* values;
};
SortedView RadixSortPairs(std::uint32_t* keys,
                          std::uint32_t* values,
                          std::uint32_t* keys_temp,
                          std::uint32_t* values_temp,
                          size_t n);

// Buckets the depth-sorted Gaussians into tiles: (*offsets)[t] .. (*offsets)[t+1]
// index (*entries), ascending (front to back) within each tile. Two counting
// passes, no sort; the result depends only on the inputs. Returns the entry count.
size_t BuildTileLists(const TileGrid& grid,
                      const ProjectedGaussian* sorted,
                      size_t n,
                      std::vector<size_t>* offsets,
                      std::vector<std::uint32_t>* entries);

}  // namespace posecompass::render_internal
