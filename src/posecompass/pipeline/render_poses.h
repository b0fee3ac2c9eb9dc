// The render stage (DESIGN §6-§7): a set of poses rendered with the CPU 3DGS
// renderer into a render folder (io/render_folder.h), a dataset the other
// commands read. `render` and `run` both call RenderPoses.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "posecompass/geometry/camera.h"
#include "posecompass/geometry/pose.h"
#include "posecompass/geometry/similarity.h"
#include "posecompass/render/prepared_scene.h"
#include "posecompass/render/renderer.h"

namespace posecompass {

struct RenderPosesOptions {
  // Frame `name` is written as <folder>/<image_folder><stem>.png, the stem being
  // the name less a trailing .png/.jpg/.jpeg ("" for `render`, "images/" for `run`).
  std::string image_folder;
  bool write_images = true;  // false: render only (for timing); the image column stays empty
  // Also <stem>.rgb.npy [H,W,3], .alpha.npy [H,W] and .depth.npy [H,W] (float32,
  // depth in dataset units).
  bool npy = false;
  std::string table_name = "poses.csv";  // the pose table's file name in the folder
};

// The image file of every frame, relative to the folder. Throws InputError for
// an empty name, an absolute one, one that leaves the folder, or two frames
// that would share a file.
std::vector<std::string> RenderImageFiles(const std::vector<std::string>& names,
                                          const RenderPosesOptions& options);

struct RenderPosesSummary {
  std::vector<RenderStats> stats;  // [frames], the renderer's own figures (no I/O)
  double seconds = 0.0;            // wall time of the whole call, writing included

  double RenderMs() const;       // summed over frames
  std::uint64_t Blends() const;  // summed over frames
};

// Renders names[i] at poses[i] (world_from_cam, dataset frame; the splat sees
// splat_from_world * pose) into `folder`: the images, the pose table with its
// image column and camera.json. Progress shows on a terminal.
RenderPosesSummary RenderPoses(Renderer* renderer,
                               const PreparedScene& scene,
                               const Similarity& splat_from_world,
                               const std::vector<std::string>& names,
                               const std::vector<Pose>& poses,
                               const Intrinsics& camera,
                               const std::filesystem::path& folder,
                               const RenderPosesOptions& options);

}  // namespace posecompass
