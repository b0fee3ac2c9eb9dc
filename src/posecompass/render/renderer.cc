#include "posecompass/render/renderer.h"

#include <tbb/blocked_range.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <cmath>
#include <cstring>

#include "posecompass/render/frame_kernels.h"
#include "posecompass/util/error.h"
#include "posecompass/util/stopwatch.h"

namespace posecompass {

using render_internal::BlendFn;
using render_internal::ForEach;
using render_internal::FrameCamera;
using render_internal::ProjectedGaussian;
using render_internal::ProjectFn;
using render_internal::TileGrid;
using render_internal::TileScratch;

bool SimdLevelAvailable(SimdLevel level) {
  switch (level) {
    case SimdLevel::kBest:
    case SimdLevel::kScalar:
      return true;
    case SimdLevel::kAvx2:
#if defined(__AVX2__) && defined(__FMA__)
      return true;
#else
      return false;
#endif
    case SimdLevel::kAvx512:
#if defined(__AVX512F__)
      return true;
#else
      return false;
#endif
  }
  return false;
}

SimdLevel BestSimdLevel() {
  if (SimdLevelAvailable(SimdLevel::kAvx512)) return SimdLevel::kAvx512;
  if (SimdLevelAvailable(SimdLevel::kAvx2)) return SimdLevel::kAvx2;
  return SimdLevel::kScalar;
}

std::string_view SimdLevelName(SimdLevel level) {
  switch (level) {
    case SimdLevel::kBest:
      return "best";
    case SimdLevel::kScalar:
      return "scalar";
    case SimdLevel::kAvx2:
      return "avx2";
    case SimdLevel::kAvx512:
      return "avx512";
  }
  return "unknown";
}

void RenderOptions::Check() const {
  const bool automatic = tile_width == 0 && tile_height == 0;
  PC_CHECK_INPUT(
      automatic || (tile_width >= 1 && tile_width <= 256 && tile_height >= 1 && tile_height <= 256),
      "render options: tile size {}x{} must be within 1..256 (or 0x0 for automatic)",
      tile_width,
      tile_height);
  PC_CHECK_INPUT(threads >= 0, "render options: threads = {} must be >= 0", threads);
  for (float value : background) {
    PC_CHECK_INPUT(std::isfinite(value), "render options: background holds a non-finite value");
  }
  PC_CHECK_INPUT(std::isfinite(near_plane) && near_plane > 0.0,
                 "render options: near_plane = {} must be positive",
                 near_plane);
  PC_CHECK_INPUT(SimdLevelAvailable(simd),
                 "render options: SIMD level '{}' is not available in this build",
                 SimdLevelName(simd));
}

namespace {

// Tile arithmetic uses 16-bit tile indices and fast small divisions.
constexpr int kMaxImageSide = 32768;

void EnsureImage(Image* image, int width, int height, int channels) {
  if (image->width == width && image->height == height && image->channels == channels) return;
  image->width = width;
  image->height = height;
  image->channels = channels;
  image->data.resize(static_cast<size_t>(width) * height * channels);
}

template <class T>
size_t CapacityBytes(const std::vector<T>& v) {
  return v.capacity() * sizeof(T);
}

// Everything one frame needs besides the scene; reused frame after frame.
struct FrameWorkspace {
  std::vector<ProjectedGaussian> projected;  // [padded], chunk c's visible at c * kProjectChunk
  std::vector<std::uint32_t> chunk_counts;   // [chunks]
  std::vector<render_internal::TileRange> tile_ranges;  // [padded], beside `projected`
  std::vector<std::uint32_t> depth_keys;                // [padded], depth bits beside `projected`
  render_internal::TileBins bins;
  std::vector<std::uint64_t> tile_blends;  // [tiles]
  // Per-thread buffers, indexed by the thread's slot in the renderer's arena
  // (slot 0 when a frame runs on one thread), so there are never more than
  // the renderer's thread count of them.
  std::vector<TileScratch> scratch;
  std::vector<render_internal::SortScratch> sort_scratch;

  size_t Bytes() const {
    size_t bytes = CapacityBytes(projected) + CapacityBytes(chunk_counts) +
                   CapacityBytes(tile_ranges) + CapacityBytes(depth_keys) + bins.Bytes() +
                   CapacityBytes(tile_blends);
    for (const TileScratch& s : scratch) bytes += s.Bytes();
    for (const render_internal::SortScratch& s : sort_scratch) bytes += s.Bytes();
    return bytes;
  }
};

// This thread's slot in the current arena, or 0 for work done in sequence.
size_t Slot(bool parallel) {
  if (!parallel) return 0;
  const int slot = tbb::this_task_arena::current_thread_index();
  return slot < 0 ? 0 : static_cast<size_t>(slot);
}

template <class T>
void GrowTo(std::vector<T>* v, size_t n) {
  if (v->size() < n) v->resize(n);
}

TileGrid ChooseTileGrid(const Intrinsics& camera, const RenderOptions& options, int threads) {
  if (options.tile_width > 0) {
    return render_internal::MakeTileGrid(
        camera.width, camera.height, options.tile_width, options.tile_height);
  }
  // Bigger tiles mean fewer (Gaussian, tile) entries; smaller ones balance threads.
  TileGrid grid;
  for (int size : {64, 32, 16}) {
    grid = render_internal::MakeTileGrid(camera.width, camera.height, size, size);
    if (threads <= 1 || grid.tiles() >= 4 * threads) break;
  }
  return grid;
}

struct Kernels {
  ProjectFn project;
  BlendFn blend;
};

// Stage 1: projection, chunk by chunk; chunk c's visible Gaussians land at
// c * kProjectChunk in index order, with their tile ranges and depth keys
// beside them. Returns the visible count.
size_t ProjectAll(const PreparedScene& scene,
                  const FrameCamera& frame,
                  const TileGrid& grid,
                  ProjectFn project,
                  bool parallel,
                  FrameWorkspace& ws) {
  const size_t padded = scene.padded_size();
  const size_t chunk = render_internal::kProjectChunk;
  const size_t chunks = (padded + chunk - 1) / chunk;
  GrowTo(&ws.projected, padded);
  GrowTo(&ws.tile_ranges, padded);
  GrowTo(&ws.depth_keys, padded);
  ws.chunk_counts.resize(chunks);
  ForEach(chunks, parallel, [&](size_t c) {
    const size_t begin = c * chunk;
    const size_t end = std::min(padded, begin + chunk);
    const size_t count = project(scene, frame, begin, end, ws.projected.data() + begin);
    render_internal::ComputeTileRanges(
        grid, ws.projected.data() + begin, count, ws.tile_ranges.data() + begin);
    for (size_t j = 0; j < count; ++j) {
      std::memcpy(&ws.depth_keys[begin + j], &ws.projected[begin + j].depth, sizeof(float));
    }
    ws.chunk_counts[c] = static_cast<std::uint32_t>(count);
  });
  size_t visible = 0;
  for (const std::uint32_t count : ws.chunk_counts) visible += count;
  return visible;
}

// Stage 2: tile lists by counting, in index order, then each list sorted
// front to back (depth bits, ties by index). Returns the entry count.
size_t BinAndSort(const TileGrid& grid, bool parallel, FrameWorkspace& ws) {
  const size_t entries = render_internal::BinTiles(grid,
                                                   ws.tile_ranges.data(),
                                                   ws.depth_keys.data(),
                                                   ws.chunk_counts.data(),
                                                   ws.chunk_counts.size(),
                                                   render_internal::kProjectChunk,
                                                   parallel,
                                                   &ws.bins);
  ForEach(static_cast<size_t>(grid.tiles()), parallel, [&](size_t t) {
    const size_t begin = ws.bins.offsets[t];
    render_internal::SortTile(ws.bins.keys.data() + begin,
                              ws.bins.indices.data() + begin,
                              ws.bins.offsets[t + 1] - begin,
                              ws.sort_scratch[Slot(parallel)]);
  });
  return entries;
}

// Stage 3: every tile blended and written. Returns the blend count.
std::uint64_t BlendAll(const TileGrid& grid,
                       const RenderOptions& options,
                       BlendFn blend,
                       bool parallel,
                       FrameWorkspace& ws,
                       RenderResult* result) {
  EnsureImage(&result->rgb, grid.width, grid.height, 3);
  EnsureImage(&result->alpha, grid.width, grid.height, 1);
  EnsureImage(&result->depth, grid.width, grid.height, 1);
  const size_t tiles = static_cast<size_t>(grid.tiles());
  ws.tile_blends.resize(tiles);
  ForEach(tiles, parallel, [&](size_t t) {
    const size_t begin = ws.bins.offsets[t];
    ws.tile_blends[t] = blend(grid,
                              static_cast<int>(t),
                              ws.projected.data(),
                              ws.bins.indices.data() + begin,
                              ws.bins.offsets[t + 1] - begin,
                              options.background.data(),
                              ws.scratch[Slot(parallel)],
                              &result->rgb,
                              &result->alpha,
                              &result->depth);
  });
  std::uint64_t blends = 0;
  for (const std::uint64_t count : ws.tile_blends) blends += count;
  return blends;
}

void RenderFrame(const PreparedScene& scene,
                 const Pose& world_from_cam,
                 const Intrinsics& camera,
                 const RenderOptions& options,
                 const Kernels& kernels,
                 int threads,
                 FrameWorkspace& ws,
                 RenderResult* result) {
  camera.Check("render camera");
  PC_CHECK_INPUT(camera.width <= kMaxImageSide && camera.height <= kMaxImageSide,
                 "render camera: image size {}x{} exceeds {} pixels a side",
                 camera.width,
                 camera.height,
                 kMaxImageSide);
  const bool parallel = threads > 1;
  GrowTo(&ws.scratch, static_cast<size_t>(threads));
  GrowTo(&ws.sort_scratch, static_cast<size_t>(threads));
  Stopwatch stopwatch;
  const FrameCamera frame =
      render_internal::MakeFrameCamera(world_from_cam, camera, options.near_plane);
  const TileGrid grid = ChooseTileGrid(camera, options, threads);
  RenderStats& stats = result->stats;
  stats = RenderStats{};
  stats.gaussians = scene.size();

  stats.visible = ProjectAll(scene, frame, grid, kernels.project, parallel, ws);
  stats.preprocess_ms = 1e3 * stopwatch.Lap();
  stats.tile_entries = BinAndSort(grid, parallel, ws);
  stats.sort_ms = 1e3 * stopwatch.Lap();
  stats.blends = BlendAll(grid, options, kernels.blend, parallel, ws, result);
  stats.blend_ms = 1e3 * stopwatch.Lap();
  stats.total_ms = stats.preprocess_ms + stats.sort_ms + stats.blend_ms;
}

}  // namespace

struct Renderer::Impl {
  RenderOptions options;
  int threads = 1;
  Kernels kernels{};
  tbb::task_arena arena;
  FrameWorkspace workspace;
  // Across-frames mode: one workspace and one result per worker thread.
  struct ThreadFrame {
    FrameWorkspace workspace;
    RenderResult result;
  };
  std::vector<ThreadFrame> per_thread;  // [threads], by arena slot

  bool AcrossFrames(const Intrinsics& camera, size_t frames) const {
    if (threads <= 1 || frames <= 1) return false;
    switch (options.batch) {
      case BatchParallelism::kWithinFrame:
        return false;
      case BatchParallelism::kAcrossFrames:
        return true;
      case BatchParallelism::kAuto:
        return static_cast<long long>(camera.width) * camera.height < 320LL * 240LL;
    }
    return false;
  }
};

Renderer::Renderer(const RenderOptions& options) : impl_(std::make_unique<Impl>()) {
  options.Check();
  impl_->options = options;
  impl_->threads = options.threads > 0 ? options.threads : tbb::info::default_concurrency();
  impl_->arena.initialize(impl_->threads);
  impl_->per_thread.resize(static_cast<size_t>(impl_->threads));
  const SimdLevel level = options.simd == SimdLevel::kBest ? BestSimdLevel() : options.simd;
  impl_->kernels = {render_internal::ProjectKernel(level), render_internal::BlendKernel(level)};
}

Renderer::~Renderer() = default;

const RenderOptions& Renderer::options() const { return impl_->options; }

int Renderer::threads() const { return impl_->threads; }

void Renderer::Render(const PreparedScene& scene,
                      const Pose& world_from_cam,
                      const Intrinsics& camera,
                      RenderResult* result) {
  Impl& impl = *impl_;
  impl.arena.execute([&] {
    RenderFrame(scene,
                world_from_cam,
                camera,
                impl.options,
                impl.kernels,
                impl.threads,
                impl.workspace,
                result);
  });
}

RenderResult Renderer::Render(const PreparedScene& scene,
                              const Pose& world_from_cam,
                              const Intrinsics& camera) {
  RenderResult result;
  Render(scene, world_from_cam, camera, &result);
  return result;
}

void Renderer::RenderBatch(const PreparedScene& scene,
                           std::span<const Pose> poses,
                           const Intrinsics& camera,
                           std::vector<RenderResult>* results) {
  results->resize(poses.size());
  Impl& impl = *impl_;
  if (!impl.AcrossFrames(camera, poses.size())) {
    for (size_t i = 0; i < poses.size(); ++i) Render(scene, poses[i], camera, &(*results)[i]);
    return;
  }
  impl.arena.execute([&] {
    ForEach(poses.size(), true, [&](size_t i) {
      Impl::ThreadFrame& local = impl.per_thread[Slot(true)];
      RenderFrame(
          scene, poses[i], camera, impl.options, impl.kernels, 1, local.workspace, &(*results)[i]);
    });
  });
}

void Renderer::RenderEach(const PreparedScene& scene,
                          std::span<const Pose> poses,
                          const Intrinsics& camera,
                          const FrameConsumer& consume) {
  Impl& impl = *impl_;
  if (!impl.AcrossFrames(camera, poses.size())) {
    Impl::ThreadFrame& local = impl.per_thread[0];
    for (size_t i = 0; i < poses.size(); ++i) {
      Render(scene, poses[i], camera, &local.result);
      consume(i, local.result);
    }
    return;
  }
  impl.arena.execute([&] {
    ForEach(poses.size(), true, [&](size_t i) {
      Impl::ThreadFrame& local = impl.per_thread[Slot(true)];
      RenderFrame(
          scene, poses[i], camera, impl.options, impl.kernels, 1, local.workspace, &local.result);
      consume(i, local.result);
    });
  });
}

size_t Renderer::WorkingSetBytes() const {
  size_t bytes = impl_->workspace.Bytes();
  for (const Impl::ThreadFrame& local : impl_->per_thread) {
    bytes += local.workspace.Bytes() + CapacityBytes(local.result.rgb.data) +
             CapacityBytes(local.result.alpha.data) + CapacityBytes(local.result.depth.data);
  }
  return bytes;
}

}  // namespace posecompass
