#include "posecompass/io/dataset_export.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <string>

#include "posecompass/image/image_io.h"
#include "posecompass/io/frame_image.h"
#include "posecompass/io/pose_table.h"
#include "posecompass/io/seven_scenes_writer.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/numbers.h"

namespace posecompass {

namespace fs = std::filesystem;

std::string_view ExportLayoutName(ExportLayout layout) {
  return layout == ExportLayout::kSevenScenes ? "7scenes" : "ace";
}

ExportLayout ParseExportLayout(std::string_view name) {
  if (name == "7scenes") return ExportLayout::kSevenScenes;
  if (name == "ace") return ExportLayout::kAce;
  ThrowInputError("unknown export layout '{}' (expected 7scenes or ace)", name);
}

namespace {

// One group of frames written together: a split of the real data or a synthetic folder.
struct Source {
  const Dataset* dataset = nullptr;
  std::string prefix;  // ACE stem prefix
  bool is_test = false;
  bool is_synthetic = false;
};

// Copies a frame's image byte for byte; a distorted camera's frame is written
// undistorted (ReadFrameImage) as PNG instead, so that the files match the
// pinhole calibration written beside them.
void CopyImage(const Dataset& dataset, const Frame& frame, const fs::path& target) {
  if (dataset.distortion) {
    WritePng(target, ReadFrameImage(dataset, frame));
    return;
  }
  std::error_code ec;
  PC_CHECK_INPUT(fs::is_regular_file(frame.image_path, ec),
                 "frame {}: image {} is missing",
                 frame.name,
                 frame.image_path.string());
  fs::copy_file(frame.image_path, target, fs::copy_options::overwrite_existing, ec);
  PC_CHECK_INPUT(!ec,
                 "frame {}: cannot copy {} to {} ({})",
                 frame.name,
                 frame.image_path.string(),
                 target.string(),
                 ec.message());
}

// The focal length written to the calibration files (ACE takes one number).
double FocalLength(const Source& source, const ExportOptions& options) {
  const std::optional<Intrinsics>& intrinsics =
      source.dataset->intrinsics ? source.dataset->intrinsics : options.camera;
  PC_CHECK_INPUT(intrinsics.has_value(),
                 "{}: no intrinsics for the calibration files; pass --camera",
                 source.dataset->root.string());
  if (std::abs(intrinsics->fx - intrinsics->fy) > 0.01 * intrinsics->fx) {
    spdlog::warn("{}: fx {} and fy {} differ; the calibration files hold fx",
                 source.dataset->root.string(),
                 intrinsics->fx,
                 intrinsics->fy);
  }
  return intrinsics->fx;
}

std::string AceStem(const std::string& prefix, const Frame& frame) {
  std::string stem = frame.name;
  const std::string extension = fs::path(frame.name).extension().string();
  if (!extension.empty()) stem.resize(stem.size() - extension.size());
  std::replace(stem.begin(), stem.end(), '/', '-');
  std::replace(stem.begin(), stem.end(), '\\', '-');
  return prefix + stem;
}

void WriteAce(const std::vector<Source>& sources,
              const fs::path& out,
              const ExportOptions& options) {
  std::set<std::string> used[2];
  for (const Source& source : sources) {
    const fs::path split = out / (source.is_test ? "test" : "train");
    for (const char* folder : {"rgb", "poses", "calibration"}) CreateDirectories(split / folder);
    const std::string focal = FormatDouble(FocalLength(source, options)) + "\n";
    for (const Frame& frame : source.dataset->frames) {
      const std::string stem = AceStem(source.prefix, frame);
      PC_CHECK_INPUT(used[source.is_test ? 1 : 0].insert(stem).second,
                     "frame {}: its exported name {} is taken by another frame",
                     frame.name,
                     stem);
      const std::string extension =
          source.dataset->distortion ? ".png" : frame.image_path.extension().string();
      CopyImage(*source.dataset, frame, split / "rgb" / (stem + extension));
      WriteFileAtomic(split / "poses" / (stem + ".txt"), PoseMatrixText(frame.world_from_cam));
      WriteFileAtomic(split / "calibration" / (stem + ".txt"), focal);
    }
  }
}

void WriteSevenScenes(const std::vector<Source>& sources, const fs::path& out) {
  const Intrinsics standard = SevenScenesIntrinsics();
  std::vector<SevenScenesSequence> sequences;
  for (const Source& source : sources) {
    const auto& intrinsics = source.dataset->intrinsics;
    if (intrinsics && (intrinsics->fx != standard.fx || intrinsics->width != standard.width)) {
      spdlog::warn(
          "{}: camera fx {} at {}x{} is not the 7-Scenes default (525 at 640x480); readers of "
          "this layout will assume the default",
          source.dataset->root.string(),
          intrinsics->fx,
          intrinsics->width,
          intrinsics->height);
    }
    for (const Frame& frame : source.dataset->frames) {
      PC_CHECK_INPUT(frame.image_path.extension() == ".png" || source.dataset->distortion,
                     "frame {}: the 7scenes layout needs PNG images, got {} (use --layout ace)",
                     frame.name,
                     frame.image_path.string());
    }
    sequences.push_back({source.is_test ? Split::kTest : Split::kTrain, source.dataset->Poses()});
  }
  const std::vector<PoseTable> tables = WriteSevenScenesFolder(
      out, sequences, [&](size_t sequence, size_t frame, const fs::path& path) {
        const Dataset& dataset = *sources[sequence].dataset;
        CopyImage(dataset, dataset.frames[frame], path);
      });
  PoseTable names;  // exported name -> source
  names.extra_columns = {"source", "source_dataset"};
  for (size_t s = 0; s < sources.size(); ++s) {
    const Dataset& dataset = *sources[s].dataset;
    for (size_t i = 0; i < dataset.frames.size(); ++i) {
      names.Add(tables[s].names[i],
                dataset.frames[i].world_from_cam,
                {dataset.frames[i].name, dataset.root.string()});
    }
  }
  WritePoseTable(out / "names.csv", names);
}

}  // namespace

ExportSummary ExportDataset(const Dataset& train,
                            const std::vector<Dataset>& synthetic,
                            const std::optional<Dataset>& test,
                            const fs::path& out,
                            const ExportOptions& options) {
  PC_CHECK_INPUT(!train.frames.empty(), "{}: no training frames to export", train.root.string());
  ExportSummary summary;
  std::vector<Source> sources;
  sources.push_back({&train, "", false, false});
  summary.train_frames = static_cast<int>(train.frames.size());
  for (size_t k = 0; k < synthetic.size(); ++k) {
    sources.push_back({&synthetic[k], fmt::format("syn{}-", k), false, true});
    summary.synthetic_frames += static_cast<int>(synthetic[k].frames.size());
  }
  if (test && !test->frames.empty()) {
    sources.push_back({&*test, "", true, false});
    summary.test_frames = static_cast<int>(test->frames.size());
  }
  if (options.layout == ExportLayout::kAce) {
    WriteAce(sources, out, options);
  } else {
    WriteSevenScenes(sources, out);
  }
  spdlog::info(
      "exported {} real + {} synthetic training frames and {} test frames to {} ({} layout)",
      summary.train_frames,
      summary.synthetic_frames,
      summary.test_frames,
      out.string(),
      ExportLayoutName(options.layout));
  return summary;
}

}  // namespace posecompass
