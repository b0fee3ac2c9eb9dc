// The whole run on a cut of each real capture in ../shared/data/captures (a
// few frames at a tenth of their size, in their own formats: the room's
// COLMAP text model with its distorted 16:9 camera and its points, the
// phone's portrait transforms_train.json), with settings the size of
// `demo --quick`'s: every stage runs, the map-relative kind reads the
// capture's aspect, and the figures come in scene units.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "posecompass/experiment/regressor_stages.h"
#include "posecompass/image/image_io.h"
#include "posecompass/image/resize.h"
#include "posecompass/pipeline/run_pipeline.h"
#include "posecompass/util/files.h"
#include "posecompass/util/temp_folder.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

const fs::path kCaptureRoot = fs::path(POSECOMPASS_SHARED_DATA) / "captures";

// Writes `source` shrunk by `scale` to `target` (JPEG).
void WriteShrunk(const fs::path& source, const fs::path& target, double scale) {
  const Image image = ReadImage(source);
  const int width = static_cast<int>(image.width * scale + 0.5);
  const int height = static_cast<int>(image.height * scale + 0.5);
  fs::create_directories(target.parent_path());
  WriteJpeg(target, ResizeArea(image, width, height));
}

// The room's text model cut to its first `frames` images and 2,000 points
// (their tracks dropped), the camera and images at a tenth of their size.
fs::path CutRoom(const fs::path& folder, int frames) {
  const fs::path room = kCaptureRoot / "room";
  const fs::path model = folder / "room";
  fs::create_directories(model);
  // cameras.txt: "1 OPENCV W H fx fy cx cy k1 k2 p1 p2"; the distortion is
  // in normalised coordinates and stays.
  const std::string camera_text = ReadTextFile(room / "text" / "cameras.txt");
  std::string cameras;
  for (const std::string_view line : SplitLines(camera_text)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream in{std::string(line)};
    std::string id, name;
    double width, height, fx, fy, cx, cy;
    in >> id >> name >> width >> height >> fx >> fy >> cx >> cy;
    std::string rest;
    std::getline(in, rest);
    cameras += fmt::format("{} {} {} {} {} {} {} {}{}\n",
                           id,
                           name,
                           192,
                           108,
                           fx / 10,
                           fy / 10,
                           cx / 10,
                           cy / 10,
                           rest);
  }
  WriteFileAtomic(model / "cameras.txt", cameras);
  // images.txt: after the comments, two lines per image (its pose, then its
  // 2D points, dropped here).
  const std::string image_text = ReadTextFile(room / "text" / "images.txt");
  std::vector<std::string_view> lines;
  for (const std::string_view line : SplitLines(image_text)) {
    if (!line.empty() && line[0] == '#') continue;
    lines.push_back(line);
  }
  std::string images;
  for (size_t i = 0; i + 1 < lines.size() && static_cast<int>(i / 2) < frames; i += 2) {
    images += std::string(lines[i]) + "\n\n";
    const std::string name(lines[i].substr(lines[i].rfind(' ') + 1));
    WriteShrunk(room / "images" / name, folder / "images" / name, 0.1);
  }
  WriteFileAtomic(model / "images.txt", images);
  const std::string point_text = ReadTextFile(room / "text" / "points3D.txt");
  std::string points;
  int count = 0;
  for (const std::string_view line : SplitLines(point_text)) {
    if (line.empty() || line[0] == '#' || count >= 2000) continue;
    std::istringstream in{std::string(line)};
    std::string id, x, y, z, r, g, b, error;
    in >> id >> x >> y >> z >> r >> g >> b >> error;
    points += fmt::format("{} {} {} {} {} {} {} {}\n", id, x, y, z, r, g, b, error);
    ++count;
  }
  WriteFileAtomic(model / "points3D.txt", points);
  return model;
}

// The phone capture's first `frames` frames at a tenth of their size
// (72x128, portrait), its transforms_train.json alone.
fs::path CutGum(const fs::path& folder, int frames) {
  const fs::path gum = kCaptureRoot / "gum";
  Json transforms = Json::parse(ReadTextFile(gum / "transforms_train.json"));
  for (const char* key : {"fl_x", "fl_y", "cx", "cy", "w", "h"}) {
    if (transforms.contains(key)) transforms[key] = transforms[key].get<double>() / 10;
  }
  transforms.erase("camera_angle_x");
  transforms.erase("camera_angle_y");
  Json kept = Json::array();
  for (const Json& frame : transforms["frames"]) {
    if (static_cast<int>(kept.size()) >= frames) break;
    const std::string file = frame["file_path"].get<std::string>();
    WriteShrunk(gum / file, folder / "gum" / file, 0.1);
    kept.push_back(frame);
  }
  transforms["frames"] = kept;
  WriteFileAtomic(folder / "gum" / "transforms_train.json", transforms.dump(1));
  return folder / "gum";
}

// `demo --quick`-sized settings: a small reconstruction, pool and training.
RunConfig QuickCaptureConfig(const fs::path& train, const fs::path& work) {
  RunConfig config;
  config.train = train;
  config.work = work;
  config.test_every = 4;
  config.model.enabled = true;
  config.reconstruct.enabled = true;
  config.reconstruct.width = 0;  // the cut's own 1/10 size
  config.reconstruct.options.iterations = 150;
  config.reconstruct.options.max_gaussians = 20000;
  config.candidates.pool_size = 300;
  config.model.training.epochs = 3;
  config.model.map_relative.training.epochs = 3;
  config.model.folds.folds = 2;
  config.model.fold_epochs = 2;
  config.finetune.training.epochs = 1;
  config.model.training.threads = 1;
  return config.WithReconstruction();
}

void ExpectAWholeRunInSceneUnits(const fs::path& capture, const fs::path& work) {
  const RunConfig config = QuickCaptureConfig(capture, work);
  const PipelineSummary summary = RunPipeline(config, {}, RegressorHooks(config));
  EXPECT_NE(summary.Find("report"), nullptr);
  const Json eval = Json::parse(ReadTextFile(work / "eval.json"));
  ASSERT_TRUE(eval.is_object()) << eval.dump();
  const std::string text = eval.dump();
  EXPECT_NE(text.find("\"units\":\"scene\""), std::string::npos) << text.substr(0, 400);
  EXPECT_NE(text.find("median_translation_fraction"), std::string::npos);
  EXPECT_TRUE(fs::is_regular_file(work / "report.html"));
  // The baseline's map errors are scene units, named so.
  const Json baseline = Json::parse(ReadTextFile(work / "finetune" / "baseline.json"));
  EXPECT_TRUE(baseline["coordinates"].contains("test_median_error_units")) << baseline.dump();
  EXPECT_FALSE(baseline["coordinates"].contains("test_median_error_m"));
}

class CaptureRun : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::is_directory(kCaptureRoot)) {
      GTEST_SKIP() << kCaptureRoot << " is absent (../shared/data: see its README)";
    }
  }
  TempFolder folder_{"capture_run"};
};

TEST_F(CaptureRun, TheRoomsColmapModelRunsEveryStage) {
  const fs::path model = CutRoom(folder_.path(), 12);
  ExpectAWholeRunInSceneUnits(model, folder_.path() / "work");
}

TEST_F(CaptureRun, ThePhoneCapturesPortraitFramesRunEveryStage) {
  const fs::path capture = CutGum(folder_.path(), 16);
  ExpectAWholeRunInSceneUnits(capture, folder_.path() / "work");
}

}  // namespace
}  // namespace posecompass
