// Exports the augmented training set (real + synthetic frames) for other
// regressors (DESIGN §7): a 7-Scenes-style scene folder, or the DSAC*/ACE
// layout that MaRepo fine-tuning reads.
#pragma once

#include <filesystem>
#include <optional>
#include <string_view>
#include <vector>

#include "posecompass/geometry/camera.h"
#include "posecompass/io/dataset.h"

namespace posecompass {

enum class ExportLayout {
  // TrainSplit.txt / TestSplit.txt and seq-XX/frame-XXXXXX.{color.png,pose.txt}:
  // seq-01 the real training frames, seq-02.. one per synthetic folder, then
  // the real test frames; names.csv maps every exported frame to its source.
  kSevenScenes,
  // <split>/rgb/<stem>.<ext>, <split>/poses/<stem>.txt (4x4 camera-to-world,
  // OpenCV axes), <split>/calibration/<stem>.txt (the focal length in pixels).
  // The stem is the frame name without its image extension, '/' turned into
  // '-'; synthetic frames get the prefix "syn<k>-" (k = the folder's index).
  kAce,
};

// "7scenes" / "ace": the one place these names live.
std::string_view ExportLayoutName(ExportLayout layout);
ExportLayout ParseExportLayout(std::string_view name);

struct ExportOptions {
  ExportLayout layout = ExportLayout::kAce;
  // Intrinsics for a dataset that carries none (e.g. Cambridge); a dataset's
  // own intrinsics win.
  std::optional<Intrinsics> camera;
};

struct ExportSummary {
  int train_frames = 0;      // real training frames
  int synthetic_frames = 0;  // from all synthetic folders
  int test_frames = 0;       // real test frames
};

// Writes `out` from the real training split, any synthetic datasets (render
// folders) and, when given, the real test split. Images are copied byte for
// byte (the 7-Scenes layout needs PNG), except a distorted camera's, which are
// written undistorted as PNG (`<stem>.png` in the ACE layout). Throws
// InputError naming the frame for a missing image, a dataset without
// intrinsics (ACE) or a name collision.
ExportSummary ExportDataset(const Dataset& train,
                            const std::vector<Dataset>& synthetic,
                            const std::optional<Dataset>& test,
                            const std::filesystem::path& out,
                            const ExportOptions& options);

}  // namespace posecompass
