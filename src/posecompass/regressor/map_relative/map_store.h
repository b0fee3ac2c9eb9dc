// A stored result of a map-relative model: each frame's coordinate map and
// its RANSAC-PnP pose (the head's start pose and the PnP reference's pose),
// keyed by frame name, in two parts: the training frames and the test frames.
// With the coordinate network frozen (`finetune --adapt head`) every fine-tune
// of one baseline sees the same maps of the real frames, so the pipeline's
// baseline stage computes them once (models/baseline_maps.bin) and every
// fine-tune and prediction reads them instead of running the network and the
// refinement again (MapRegressor::FinetuneHeadOnMaps, PredictFromMaps).
//
// The file (little-endian): "PCMAPS\r\n", version (u32 = 1), then per part
// the frame count (u64) and per frame: name length (u32), name bytes, cols,
// rows, cell (i32 each), cols*rows points (3 float32 each, metres, world
// frame), cols*rows validity bytes, the PnP result (found: u8; world_from_cam
// translation xyz and quaternion wxyz: 7 float64; inliers, correspondences:
// i32 each); last the FNV-1a 64 hash (u64) of every byte before it.
#pragma once

#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

#include "posecompass/pnp/pnp.h"
#include "posecompass/synth/coordinate_maps.h"

namespace posecompass {

struct StoredMaps {
  std::vector<std::string> names;   // frame names, one per map, each once
  std::vector<CoordinateMap> maps;  // as MapRegressor::PredictCoordinates gave them
  std::vector<PnpResult> starts;    // MapRegressor::StartPoses of the maps

  size_t size() const { return names.size(); }
  // The rows of `wanted` (each a name of this part), in that order. Throws
  // InputError naming `where` for a name that is not here.
  StoredMaps Select(const std::vector<std::string>& wanted, const std::string& where) const;
};

struct MapStore {
  StoredMaps train;  // the training frames
  StoredMaps test;   // the test frames
};

// Writes `store` to `path` atomically (a temporary file, then renamed).
// Throws InputError for a part whose names, maps and starts disagree in count
// or whose names repeat.
void WriteMapStore(const std::filesystem::path& path, const MapStore& store);
// Reads a file WriteMapStore wrote. Throws InputError naming the file for a
// missing, truncated or corrupt one (one line).
MapStore ReadMapStore(const std::filesystem::path& path);

}  // namespace posecompass
