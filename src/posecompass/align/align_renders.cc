#include "posecompass/align/align_renders.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <exception>
#include <nlohmann/json.hpp>
#include <set>

#include "posecompass/align/colour_transfer.h"
#include "posecompass/geometry/similarity.h"
#include "posecompass/image/image_io.h"
#include "posecompass/image/resize.h"
#include "posecompass/io/frame_image.h"
#include "posecompass/io/render_folder.h"
#include "posecompass/ranking/pose_index.h"
#include "posecompass/render/renderer.h"
#include "posecompass/scene/scene_io.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/progress.h"
#include "posecompass/util/stopwatch.h"

namespace posecompass {

namespace fs = std::filesystem;

void AlignOptions::Check() const {
  PC_CHECK_INPUT(method != AlignMethod::kModel || !model.empty(),
                 "--method model needs --model FILE");
  PC_CHECK_INPUT(
      method != AlignMethod::kLearned || (!splat.empty() && !camera.empty()),
      "--method learned needs --splat SCENE and --camera FILE to render the training poses");
  PC_CHECK_INPUT(std::isfinite(lambda) && lambda >= 0, "lambda {} must be non-negative", lambda);
  PC_CHECK_INPUT(max_pairs >= kMinPairs, "max pairs {} must be at least {}", max_pairs, kMinPairs);
  if (method == AlignMethod::kLearned) learned.Check();
}

std::string AlignSummary::Report() const {
  std::string report =
      fmt::format("aligned {} renders with '{}' against {} real images in {:.1f} s",
                  images,
                  AlignMethodName(method),
                  references,
                  seconds);
  if (learned && learned->heldout_pairs > 0) {
    report += fmt::format("; held-out pairs ({}): L1 {:.4f} -> {:.4f}, PSNR {:.2f} -> {:.2f} dB",
                          learned->heldout_pairs,
                          learned->heldout_before.l1,
                          learned->heldout_after.l1,
                          learned->heldout_before.psnr_db,
                          learned->heldout_after.psnr_db);
  }
  return report;
}

namespace {

// An image as 3-channel sRGB floats (gray repeated).
Image ToRgb(Image image) {
  if (image.channels == 3) return image;
  Image rgb(image.width, image.height, 3);
  for (size_t p = 0; p < image.pixels(); ++p) {
    for (int c = 0; c < 3; ++c) rgb.data[3 * p + static_cast<size_t>(c)] = image.data[p];
  }
  return rgb;
}

// A render (PNG or JPEG; pinhole) as RGB.
Image ReadRgb(const fs::path& path) { return ToRgb(ReadImage(path)); }

// A real frame of `dataset` as RGB, undistorted to its pinhole camera.
Image ReadRealRgb(const Dataset& dataset, const Frame& frame) {
  return ToRgb(ReadFrameImage(dataset, frame));
}

Image ResizeTo(const Image& image, int width, int height) {
  if (image.width == width && image.height == height) return image;
  return width < image.width ? ResizeArea(image, width, height)
                             : ResizeBilinear(image, width, height);
}

// Where a render's image goes under the output folder: its path relative to
// the render folder, or images/<file name> when it lies outside.
fs::path RelativeImagePath(const Frame& frame, const fs::path& root) {
  const fs::path relative = frame.image_path.lexically_relative(root);
  if (relative.empty() || *relative.begin() == "..")
    return fs::path("images") / frame.image_path.filename();
  return relative;
}

// Renders `count` evenly spaced training poses and pairs them with their real
// images (resized to the render size).
LearnedAlignment TrainLearned(const Dataset& real,
                              int width,
                              int height,
                              const AlignOptions& options,
                              LearnedAlignmentSummary* summary) {
  SceneReadOptions read_options;
  read_options.drop_invalid = options.drop_invalid;
  const GaussianScene scene = ReadScene(options.splat, read_options);
  const PreparedScene prepared(scene);
  const Similarity splat_from_world =
      options.splat_from_world.empty() ? Similarity{} : ReadSimilarity(options.splat_from_world);
  const Intrinsics camera = ReadCamera(options.camera).Resized(width, height);
  RenderOptions render_options;
  render_options.threads = options.learned.threads;
  Renderer renderer(render_options);
  const int n = static_cast<int>(real.frames.size());
  const int count = std::min(n, options.max_pairs);
  std::vector<Image> renders, reals;
  ProgressBar progress("rendering training poses", count);
  for (int k = 0; k < count; ++k) {
    const Frame& frame = real.frames[static_cast<size_t>(static_cast<long long>(k) * n / count)];
    Image render =
        renderer.Render(prepared, splat_from_world.TransformPose(frame.world_from_cam), camera).rgb;
    for (float& v : render.data) v = std::clamp(v, 0.0f, 1.0f);
    renders.push_back(std::move(render));
    reals.push_back(ResizeTo(ReadRealRgb(real, frame), width, height));
    progress.Advance();
  }
  progress.Finish();
  return LearnedAlignment::Train(renders, reals, options.learned, summary);
}

nlohmann::json SummaryJson(const AlignSummary& summary) {
  nlohmann::json json;
  json["method"] = std::string(AlignMethodName(summary.method));
  json["images"] = summary.images;
  json["references"] = summary.references;
  json["seconds"] = summary.seconds;
  if (summary.learned) {
    const LearnedAlignmentSummary& learned = *summary.learned;
    json["learned"] = {{"train_pairs", learned.train_pairs},
                       {"heldout_pairs", learned.heldout_pairs},
                       {"heldout_l1_before", learned.heldout_before.l1},
                       {"heldout_l1_after", learned.heldout_after.l1},
                       {"heldout_psnr_db_before", learned.heldout_before.psnr_db},
                       {"heldout_psnr_db_after", learned.heldout_after.psnr_db}};
  }
  return json;
}

}  // namespace

AlignSummary AlignRenderFolder(const fs::path& renders,
                               const Dataset& real,
                               const fs::path& out,
                               const AlignOptions& options) {
  options.Check();
  std::error_code ec;
  PC_CHECK_INPUT(!fs::equivalent(renders, out, ec),
                 "--out {} is the render folder itself; choose another",
                 out.string());
  const Stopwatch stopwatch;
  const Dataset synthetic = ReadDataset(renders);
  PC_CHECK_INPUT(!synthetic.frames.empty(), "{}: no renders to align", renders.string());
  PC_CHECK_INPUT(
      !real.frames.empty(), "{}: no real training frames to align to", real.root.string());
  const std::vector<Pose> real_poses = real.Poses();
  const double sigma_t = ComputeSigmaT(real_poses);
  PC_CHECK_INPUT(sigma_t > 0,
                 "{}: the real poses need at least two distinct centres (sigma_t = 0)",
                 real.root.string());
  const PoseIndex index(real_poses, sigma_t, options.lambda);
  const size_t n = synthetic.frames.size();
  std::vector<size_t> nearest(n);
  for (size_t i = 0; i < n; ++i)
    nearest[i] = index.Nearest(synthetic.frames[i].world_from_cam, 1)[0].index;

  AlignSummary summary;
  summary.method = options.method;
  summary.images = static_cast<int>(n);
  summary.references = static_cast<int>(std::set<size_t>(nearest.begin(), nearest.end()).size());
  RenderFolderWriter writer(out, {"reference"});
  std::vector<fs::path> outputs(n);  // where each aligned image goes
  for (size_t i = 0; i < n; ++i) {
    outputs[i] = writer.Add(synthetic.frames[i].name,
                            synthetic.frames[i].world_from_cam,
                            RelativeImagePath(synthetic.frames[i], synthetic.root).generic_string(),
                            {real.frames[nearest[i]].name});
  }

  std::optional<LearnedAlignment> learned;
  std::optional<ScriptAlignment> script;
  if (options.method == AlignMethod::kLearned) {
    const Image first = ReadRgb(synthetic.frames[0].image_path);
    summary.learned.emplace();
    learned.emplace(TrainLearned(real, first.width, first.height, options, &*summary.learned));
  } else if (options.method == AlignMethod::kModel) {
    script.emplace(ScriptAlignment::Load(options.model));
  }

  const auto align_one = [&](size_t i) {
    const Frame& frame = synthetic.frames[i];
    if (options.method == AlignMethod::kNone) {
      const Image check = ReadImage(frame.image_path);  // the same error as the other methods
      WritePng(outputs[i], check);
      return;
    }
    const Image render = ReadRgb(frame.image_path);
    Image aligned;
    if (options.method == AlignMethod::kLearned) {
      aligned = learned->Apply(render);
    } else {
      const Image reference = ReadRealRgb(real, real.frames[nearest[i]]);
      switch (options.method) {
        case AlignMethod::kReinhard:
          aligned = ReinhardTransfer(render, reference);
          break;
        case AlignMethod::kHistogram:
          aligned = MatchHistograms(render, reference);
          break;
        default:
          aligned = script->Apply(render, ResizeTo(reference, render.width, render.height));
          break;
      }
    }
    WritePng(outputs[i], aligned);
  };

  ProgressBar progress(fmt::format("aligning ({})", AlignMethodName(options.method)),
                       static_cast<long long>(n));
  const bool uses_torch =
      options.method == AlignMethod::kLearned || options.method == AlignMethod::kModel;
  if (uses_torch) {
    // libtorch parallelises each image itself.
    for (size_t i = 0; i < n; ++i) {
      align_one(i);
      progress.Advance();
    }
  } else {
    std::vector<std::string> errors(n);
    tbb::parallel_for(size_t{0}, n, [&](size_t i) {
      try {
        align_one(i);
      } catch (const std::exception& e) {
        errors[i] = e.what();
      }
      progress.Advance();
    });
    for (const std::string& error : errors) {
      if (!error.empty()) throw InputError(error);
    }
  }
  progress.Finish();

  writer.Write(nullptr);
  // The renders' camera.json as it is (the aligned images keep their size).
  if (fs::is_regular_file(synthetic.root / "camera.json", ec)) {
    WriteFileAtomic(out / "camera.json", ReadTextFile(synthetic.root / "camera.json"));
  }
  summary.seconds = stopwatch.Seconds();
  WriteFileAtomic(out / "alignment.json", SummaryJson(summary).dump(2) + "\n");
  spdlog::info("{}", summary.Report());
  return summary;
}

}  // namespace posecompass
