#include "posecompass/pipeline/render_poses.h"

#include <algorithm>
#include <cctype>
#include <set>

#include "posecompass/image/image_io.h"
#include "posecompass/io/render_folder.h"
#include "posecompass/util/error.h"
#include "posecompass/util/progress.h"
#include "posecompass/util/stopwatch.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;

bool EndsWithImageExtension(const std::string& name, std::string* stem) {
  for (const std::string extension : {".png", ".jpg", ".jpeg"}) {
    if (name.size() <= extension.size()) continue;
    std::string tail = name.substr(name.size() - extension.size());
    std::transform(tail.begin(), tail.end(), tail.begin(), [](unsigned char c) {
      return static_cast<char>(std::tolower(c));
    });
    if (tail == extension) {
      *stem = name.substr(0, name.size() - extension.size());
      return true;
    }
  }
  return false;
}

// Where frame `name` is written, relative to the output folder, without
// extension: the name less a trailing image extension. Names that would
// leave the folder are refused.
std::string OutputStem(const std::string& name) {
  PC_CHECK_INPUT(!name.empty(), "--poses: a frame has an empty name");
  const fs::path path(name);
  PC_CHECK_INPUT(path.is_relative() && !path.has_root_name(),
                 "--poses: frame name '{}' is an absolute path",
                 name);
  for (const fs::path& part : path) {
    PC_CHECK_INPUT(part != "..", "--poses: frame name '{}' leaves the output folder", name);
  }
  std::string stem;
  return EndsWithImageExtension(name, &stem) ? stem : name;
}

}  // namespace

std::vector<std::string> RenderImageFiles(const std::vector<std::string>& names,
                                          const RenderPosesOptions& options) {
  std::vector<std::string> files;
  std::set<std::string> seen;
  for (const std::string& name : names) {
    const std::string file = options.image_folder + OutputStem(name) + ".png";
    PC_CHECK_INPUT(
        seen.insert(file).second, "--poses: two frames would both be written as '{}'", file);
    files.push_back(file);
  }
  return files;
}

double RenderPosesSummary::RenderMs() const {
  double total = 0.0;
  for (const RenderStats& frame : stats) total += frame.total_ms;
  return total;
}

std::uint64_t RenderPosesSummary::Blends() const {
  std::uint64_t total = 0;
  for (const RenderStats& frame : stats) total += frame.blends;
  return total;
}

RenderPosesSummary RenderPoses(Renderer* renderer,
                               const PreparedScene& scene,
                               const Similarity& splat_from_world,
                               const std::vector<std::string>& names,
                               const std::vector<Pose>& poses,
                               const Intrinsics& camera,
                               const fs::path& folder,
                               const RenderPosesOptions& options) {
  const Stopwatch stopwatch;
  const std::vector<std::string> files = RenderImageFiles(names, options);
  RenderFolderWriter writer(folder);
  std::vector<fs::path> images;  // [frames], without extension
  std::vector<Pose> splat_poses;
  for (size_t i = 0; i < names.size(); ++i) {
    const fs::path image = writer.Add(names[i], poses[i], options.write_images ? files[i] : "");
    images.push_back(fs::path(image).replace_extension());
    splat_poses.push_back(splat_from_world.TransformPose(poses[i]));
  }
  RenderPosesSummary summary;
  summary.stats.resize(poses.size());
  ProgressBar progress("render", static_cast<long long>(poses.size()));
  const float depth_scale = static_cast<float>(1.0 / splat_from_world.scale);
  renderer->RenderEach(scene, splat_poses, camera, [&](size_t i, const RenderResult& frame) {
    summary.stats[i] = frame.stats;
    if (options.write_images) {
      const std::string base = images[i].string();
      WritePng(base + ".png", frame.rgb);
      if (options.npy) {
        WriteNpy(base + ".rgb.npy", frame.rgb);
        WriteNpy(base + ".alpha.npy", frame.alpha);
        if (depth_scale == 1.0f) {
          WriteNpy(base + ".depth.npy", frame.depth);
        } else {
          // Depth in dataset units, as the poses are.
          Image depth = frame.depth;
          for (float& value : depth.data) value *= depth_scale;
          WriteNpy(base + ".depth.npy", depth);
        }
      }
    }
    progress.Advance();
  });
  progress.Finish();
  writer.Write(&camera, options.table_name);
  summary.seconds = stopwatch.Seconds();
  return summary;
}

}  // namespace posecompass
