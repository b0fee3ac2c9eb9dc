// The tile-based, multithreaded CPU 3D Gaussian Splatting renderer
// (DESIGN §6 "Renderer semantics": graphdeco-inria's forward pass made tile
// independent).
//
// Per frame: project every Gaussian of a PreparedScene (vectorised over
// Gaussians), cull (near plane, determinant, image bounds), evaluate SH colour,
// sort front to back by view z (ties by index, an LSD radix sort), bucket the
// Gaussians into tiles by counting, then blend each tile with 8 or 16 pixels
// per SIMD instruction. Each Gaussian's pixel bounding box follows from the
// exact condition opacity * exp(power) >= 1/255, and every (Gaussian, pixel)
// pair inside it is evaluated with the same arithmetic whatever the tiling, so
// the image is the same bit for bit for any tile size, thread count or SIMD
// width (scalar, AVX2, AVX-512).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string_view>
#include <vector>

#include "posecompass/geometry/camera.h"
#include "posecompass/geometry/pose.h"
#include "posecompass/image/image.h"
#include "posecompass/render/prepared_scene.h"

namespace posecompass {

// Which instruction set the kernels use. All give identical images.
enum class SimdLevel { kBest, kScalar, kAvx2, kAvx512 };

// How a batch of frames is spread over threads. Both give identical images.
enum class BatchParallelism {
  kAuto,          // across frames for small images (< 320x240 pixels), else within
  kWithinFrame,   // frames one after another, tiles of a frame in parallel
  kAcrossFrames,  // one frame per thread, its tiles in sequence
};

struct RenderOptions {
  // Tile size in pixels (1..256 each), or 0 for both to choose per frame: 64
  // when a frame runs on one thread, else the largest of 64, 32, 16 that
  // gives every thread 4 tiles. A performance knob only: images never change.
  int tile_width = 0;
  int tile_height = 0;
  // Worker threads; 0 uses every core.
  int threads = 0;
  // Linear RGB added as T * background where the splat leaves transmittance T.
  std::array<float, 3> background = {0.0f, 0.0f, 0.0f};
  // Gaussians whose centre has view-space z <= near_plane (scene units) are culled.
  double near_plane = 0.2;
  // Kernel instruction set; kBest picks the widest one compiled in.
  SimdLevel simd = SimdLevel::kBest;
  // Threading of RenderBatch / RenderEach.
  BatchParallelism batch = BatchParallelism::kAuto;

  // Throws InputError naming the field for a value out of range or a SIMD
  // level this build lacks.
  void Check() const;
};

struct RenderStats {
  size_t gaussians = 0;      // Gaussians in the prepared scene
  size_t visible = 0;        // after culling: in front, on screen, det > 0
  size_t tile_entries = 0;   // (Gaussian, tile) pairs in the tile lists
  std::uint64_t blends = 0;  // (Gaussian, pixel) pairs composited
  double preprocess_ms = 0;  // projection, culling, SH colour
  double sort_ms = 0;        // depth sort and tile lists
  double blend_ms = 0;       // per-tile blending and output
  double total_ms = 0;       // the whole frame
};

struct RenderResult {
  Image rgb;    // [H, W, 3] linear colour C + T * background (not clamped)
  Image alpha;  // [H, W, 1] 1 - T
  Image depth;  // [H, W, 1] expected view z D / max(1 - T, 1e-10), scene units
  RenderStats stats;
};

// Whether this build (and CPU) runs the kernels of `level`.
bool SimdLevelAvailable(SimdLevel level);
// The level kBest resolves to.
SimdLevel BestSimdLevel();
std::string_view SimdLevelName(SimdLevel level);

// Called with each rendered frame: index into the batch and the frame. In
// kAcrossFrames mode it runs concurrently on worker threads (each call with its
// own result object) and must be thread safe; the reference is valid only
// during the call.
using FrameConsumer = std::function<void(size_t index, const RenderResult& frame)>;

// Holds the per-frame working buffers (projected Gaussians, sort keys, tile
// lists, tile state, output images) and reuses them: rendering many frames
// costs no allocation once the largest frame has been seen, and memory stays at
// the scene plus one frame's working set per thread in use. One caller at a
// time: give each thread of your own its own Renderer (threads = 1), or let
// RenderBatch / RenderEach spread frames over the renderer's threads.
class Renderer {
 public:
  explicit Renderer(const RenderOptions& options = {});
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  const RenderOptions& options() const;
  // Threads actually used.
  int threads() const;

  // Renders one view into `result`, reusing its images when the size matches.
  void Render(const PreparedScene& scene,
              const Pose& world_from_cam,
              const Intrinsics& camera,
              RenderResult* result);
  RenderResult Render(const PreparedScene& scene,
                      const Pose& world_from_cam,
                      const Intrinsics& camera);

  // Renders poses[i] into (*results)[i] (resized to poses.size(); existing
  // images are reused). Memory grows with the batch: use RenderEach for long
  // pose lists.
  void RenderBatch(const PreparedScene& scene,
                   std::span<const Pose> poses,
                   const Intrinsics& camera,
                   std::vector<RenderResult>* results);

  // Renders every pose and hands each frame to `consume` (see FrameConsumer),
  // holding at most one frame per thread.
  void RenderEach(const PreparedScene& scene,
                  std::span<const Pose> poses,
                  const Intrinsics& camera,
                  const FrameConsumer& consume);

  // Bytes of working buffers currently held (excluding the scene and the
  // caller's RenderResult objects).
  size_t WorkingSetBytes() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace posecompass
