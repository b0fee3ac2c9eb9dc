#include "posecompass/pipeline/demo_scene.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "posecompass/image/image_io.h"
#include "posecompass/io/dataset.h"
#include "posecompass/io/pose_table.h"
#include "posecompass/pipeline/run_config.h"
#include "posecompass/procedural/procedural_scene.h"
#include "posecompass/render/renderer.h"
#include "posecompass/scene/scene_io.h"
#include "posecompass/synth/trajectory.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/random.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;
using Eigen::Vector3d;
using Eigen::Vector3f;

constexpr double kHalfSize = 3.0;  // the room is [-3, 3] x [-3, 3] x [0, kHeight] m
constexpr double kHeight = 2.8;

// Square tiles of `size` metres in two colours with darker grout: repetitive texture.
Texture TileTexture(const Vector3f& a, const Vector3f& b, double size) {
  return [a, b, size](double u, double v) -> Vector3f {
    const double fu = u / size - std::floor(u / size);
    const double fv = v / size - std::floor(v / size);
    if (fu < 0.06 || fv < 0.06) return 0.35f * a;
    const long long parity = static_cast<long long>(std::floor(u / size) + std::floor(v / size));
    return parity % 2 == 0 ? a : b;
  };
}

// Vertical stripes of `period` metres: repetitive along one direction only.
Texture StripeTexture(const Vector3f& a, const Vector3f& b, double period) {
  return [a, b, period](double u, double) -> Vector3f {
    return u / period - std::floor(u / period) < 0.5 ? a : b;
  };
}

class RoomBuilder {
 public:
  RoomBuilder(double spacing, GaussianScene* scene) : spacing_(spacing), scene_(scene) {}

  void Patch(const Vector3d& origin,
             const Vector3d& u,
             const Vector3d& v,
             double width,
             double height,
             const Texture& texture) const {
    PatchOptions patch;
    patch.origin = origin;
    patch.u_axis = u;
    patch.v_axis = v;
    patch.width = width;
    patch.height = height;
    patch.spacing = spacing_;
    AddTexturedPatch(patch, texture, scene_);
  }

  // An open-bottomed box standing on the floor: four sides and a lid.
  void Box(const Vector3d& corner, const Vector3d& size, const Texture& texture) const {
    const Vector3d x = Vector3d::UnitX();
    const Vector3d y = Vector3d::UnitY();
    const Vector3d z = Vector3d::UnitZ();
    Patch(corner, x, z, size.x(), size.z(), texture);
    Patch(corner + Vector3d(0, size.y(), 0), x, z, size.x(), size.z(), texture);
    Patch(corner, y, z, size.y(), size.z(), texture);
    Patch(corner + Vector3d(size.x(), 0, 0), y, z, size.y(), size.z(), texture);
    Patch(corner + Vector3d(0, 0, size.z()), x, y, size.x(), size.y(), texture);
  }

 private:
  double spacing_;
  GaussianScene* scene_;
};

GaussianScene BuildRoom(double spacing, uint64_t seed) {
  GaussianScene scene;
  const RoomBuilder room(spacing, &scene);
  const Vector3d x = Vector3d::UnitX();
  const Vector3d y = Vector3d::UnitY();
  const Vector3d z = Vector3d::UnitZ();
  const double s = kHalfSize;
  const double w = 2 * kHalfSize;
  room.Patch({-s, s, 0}, x, z, w, kHeight, NoiseTexture({0.85f, 0.7f, 0.5f}, 0.2, seed * 8 + 1));
  room.Patch(
      {-s, -s, 0}, x, z, w, kHeight, TileTexture({0.8f, 0.8f, 0.75f}, {0.3f, 0.45f, 0.6f}, 0.3));
  room.Patch({s, -s, 0}, y, z, w, kHeight, UniformTexture({0.78f, 0.78f, 0.74f}));
  room.Patch({-s, -s, 0}, y, z, w, kHeight, NoiseTexture({0.5f, 0.65f, 0.55f}, 0.7, seed * 8 + 2));
  room.Patch({-s, -s, 0}, x, y, w, w, TileTexture({0.55f, 0.4f, 0.3f}, {0.7f, 0.55f, 0.4f}, 0.5));
  room.Patch({-s, -s, kHeight}, x, y, w, w, UniformTexture({0.92f, 0.92f, 0.9f}));
  room.Box({1.4, 1.3, 0}, {0.6, 0.6, 0.8}, NoiseTexture({0.7f, 0.3f, 0.3f}, 0.08, seed * 8 + 3));
  room.Box({-2.0, 0.6, 0}, {0.5, 1.0, 0.5}, UniformTexture({0.25f, 0.35f, 0.7f}));
  room.Box({0.2, -2.2, 0},
           {0.9, 0.4, 1.1},
           StripeTexture({0.9f, 0.85f, 0.3f}, {0.2f, 0.2f, 0.2f}, 0.15));
  return scene;
}

std::vector<Pose> TrainingPath(const DemoSceneOptions& options) {
  TrajectoryOptions trajectory;
  trajectory.frames = static_cast<size_t>(options.train_frames);
  trajectory.extent = 1.2;
  trajectory.height = 1.4;
  trajectory.height_range = 0.2;
  trajectory.seed = options.seed;
  return GenerateHandheldTrajectory(trajectory);
}

// The same curve sampled at other points, moved sideways by test_offset on a
// slow circle and turned 4 degrees about the vertical: near, never on, the path.
std::vector<Pose> TestPath(const DemoSceneOptions& options) {
  TrajectoryOptions trajectory;
  trajectory.frames = static_cast<size_t>(options.test_frames);
  trajectory.extent = 1.2;
  trajectory.height = 1.4;
  trajectory.height_range = 0.2;
  trajectory.seed = options.seed;
  std::vector<Pose> poses = GenerateHandheldTrajectory(trajectory);
  const Eigen::Quaterniond turn(
      Eigen::AngleAxisd(4.0 * std::numbers::pi / 180.0, Vector3d::UnitZ()));
  for (size_t i = 0; i < poses.size(); ++i) {
    const double phase =
        6.0 * std::numbers::pi * static_cast<double>(i) / static_cast<double>(poses.size());
    poses[i].translation += options.test_offset * Vector3d(std::cos(phase), std::sin(phase), 0.0);
    poses[i].rotation = (turn * poses[i].rotation).normalized();
  }
  return poses;
}

// The fraction of (at most 120) training frames whose image holds the point.
class Coverage {
 public:
  Coverage(const std::vector<Pose>& train, const Intrinsics& camera) : camera_(camera) {
    const size_t stride = std::max<size_t>(1, train.size() / 120);
    for (size_t i = 0; i < train.size(); i += stride) cam_from_world_.push_back(train[i].Inverse());
  }
  double operator()(const Vector3f& position) const {
    size_t seen = 0;
    for (const Pose& cam_from_world : cam_from_world_) {
      const Vector3d p = cam_from_world * position.cast<double>();
      if (p.z() <= 0.2) continue;
      const double u = camera_.fx * p.x() / p.z() + camera_.cx;
      const double v = camera_.fy * p.y() / p.z() + camera_.cy;
      seen += u >= 0 && v >= 0 && u < camera_.width && v < camera_.height ? 1 : 0;
    }
    return static_cast<double>(seen) /
           static_cast<double>(std::max<size_t>(1, cam_from_world_.size()));
  }

 private:
  Intrinsics camera_;
  std::vector<Pose> cam_from_world_;
};

double NextNormal(CounterRng* rng) {
  const double u1 = std::max(rng->NextUniform(), 1e-300);
  const double u2 = rng->NextUniform();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

Image GaussianBlur(const Image& image, double sigma) {
  const int radius = static_cast<int>(std::ceil(3.0 * sigma));
  std::vector<float> kernel(static_cast<size_t>(2 * radius + 1));
  float sum = 0.0f;
  for (int k = -radius; k <= radius; ++k) {
    kernel[static_cast<size_t>(k + radius)] =
        static_cast<float>(std::exp(-0.5 * k * k / (sigma * sigma)));
    sum += kernel[static_cast<size_t>(k + radius)];
  }
  for (float& weight : kernel) weight /= sum;
  const auto pass = [&](const Image& in, int dx, int dy) {
    Image out(in.width, in.height, in.channels);
    for (int y = 0; y < in.height; ++y) {
      for (int x = 0; x < in.width; ++x) {
        for (int c = 0; c < in.channels; ++c) {
          float value = 0.0f;
          for (int k = -radius; k <= radius; ++k) {
            const int sx = std::clamp(x + k * dx, 0, in.width - 1);
            const int sy = std::clamp(y + k * dy, 0, in.height - 1);
            value += kernel[static_cast<size_t>(k + radius)] * in.at(sx, sy, c);
          }
          out.at(x, y, c) = value;
        }
      }
    }
    return out;
  };
  return pass(pass(image, 1, 0), 0, 1);
}

}  // namespace

void DemoSceneOptions::Check() const {
  PC_CHECK_INPUT(train_frames >= 2 && test_frames >= 1,
                 "demo scene: need >= 2 training and >= 1 test frames");
  PC_CHECK_INPUT(width >= 8 && height >= 8, "demo scene: frames of at least 8x8 pixels");
  PC_CHECK_INPUT(
      spacing >= 0.01 && spacing <= 0.5, "demo scene: spacing in [0.01, 0.5] m, not {}", spacing);
  PC_CHECK_INPUT(
      effects.exposure_sigma >= 0 && effects.blur_sigma_px >= 0 && effects.noise_sigma >= 0,
      "demo scene: camera effects must be >= 0");
  PC_CHECK_INPUT(poorly_seen_fraction >= 0 && rarely_seen_fraction >= poorly_seen_fraction &&
                     rarely_seen_fraction <= 1,
                 "demo scene: 0 <= poorly_seen_fraction <= rarely_seen_fraction <= 1");
  PC_CHECK_INPUT(floaters >= 0, "demo scene: floaters must be >= 0");
}

DemoScene BuildDemoScene(const DemoSceneOptions& options) {
  options.Check();
  DemoScene demo;
  demo.camera.fx = demo.camera.fy = 0.8 * options.width;
  demo.camera.cx = 0.5 * options.width;
  demo.camera.cy = 0.5 * options.height;
  demo.camera.width = options.width;
  demo.camera.height = options.height;
  demo.ground_truth = BuildRoom(options.spacing, options.seed);
  demo.train = TrainingPath(options);
  demo.test = TestPath(options);
  demo.reconstruction = demo.ground_truth;
  const Coverage coverage(demo.train, demo.camera);
  const double poorly = options.poorly_seen_fraction;
  const double rarely = options.rarely_seen_fraction;
  const auto rarely_seen = [&](const Vector3f& p) { return coverage(p) < rarely; };
  const auto poorly_seen = [&](const Vector3f& p) { return coverage(p) < poorly; };
  GaussianScene& reconstruction = demo.reconstruction;
  Blur(rarely_seen, 1.6, 0.12, &reconstruction);
  PunchHoles(poorly_seen, 0.35, 0.25, options.seed + 11, &reconstruction);
  FadeOpacity(poorly_seen, 0.45, &reconstruction);
  AddFloaters(Vector3d(-kHalfSize, -kHalfSize, 0.2),
              Vector3d(kHalfSize, kHalfSize, kHeight - 0.2),
              options.floaters,
              0.12,
              options.seed + 12,
              &reconstruction);
  return demo;
}

Image CaptureFrame(const Image& render,
                   const CameraEffects& effects,
                   uint64_t seed,
                   uint64_t frame) {
  CounterRng exposure(seed, frame, 0);
  const float gain = static_cast<float>(std::exp(effects.exposure_sigma * NextNormal(&exposure)));
  Image image = effects.blur_sigma_px > 0 ? GaussianBlur(render, effects.blur_sigma_px) : render;
  CounterRng noise(seed, frame, 1);
  for (float& value : image.data) {
    const double noisy = gain * value + effects.noise_sigma * NextNormal(&noise);
    value = static_cast<float>(std::clamp(noisy, 0.0, 1.0));
  }
  return image;
}

DemoSceneFiles WriteDemoScene(const fs::path& folder,
                              const DemoScene& scene,
                              const DemoSceneOptions& options) {
  DemoSceneFiles files;
  files.dataset = folder / "dataset";
  files.ground_truth = folder / "ground_truth.ply";
  files.reconstruction = folder / "reconstruction.ply";
  files.camera = folder / "camera.json";
  files.train_predictions = folder / "train_predictions.csv";
  CreateDirectories(files.dataset);
  WritePly(files.ground_truth, scene.ground_truth);
  WritePly(files.reconstruction, scene.reconstruction);
  WriteCameraJson(files.camera, scene.camera);
  WriteFileAtomic(files.dataset / "TrainSplit.txt", "sequence1\n");
  WriteFileAtomic(files.dataset / "TestSplit.txt", "sequence2\n");
  const PreparedScene prepared(scene.ground_truth);
  Renderer renderer;
  const std::vector<Pose> predicted =
      SimulatePredictions(scene.train, 0.03, 0.4, 8.0, options.seed + 13);
  PoseTable predictions;
  for (size_t i = 0; i < predicted.size(); ++i) {
    predictions.Add(fmt::format("seq-01/frame-{:06d}.color.png", i), predicted[i]);
  }
  WritePoseTable(files.train_predictions, predictions);
  uint64_t frame_key = 0;
  for (const auto& [sequence, poses] :
       {std::pair{"seq-01", &scene.train}, std::pair{"seq-02", &scene.test}}) {
    CreateDirectories(files.dataset / sequence);
    for (size_t i = 0; i < poses->size(); ++i) {
      const std::string stem = fmt::format("{}/frame-{:06d}", sequence, i);
      WriteFileAtomic(files.dataset / (stem + ".pose.txt"), PoseMatrixText((*poses)[i]));
      const RenderResult render = renderer.Render(prepared, (*poses)[i], scene.camera);
      WritePng(files.dataset / (stem + ".color.png"),
               CaptureFrame(render.rgb, options.effects, options.seed, frame_key++));
    }
  }
  return files;
}

RunConfig DemoRunConfig(const DemoSceneFiles& files, const fs::path& work, int k) {
  RunConfig config;
  config.work = work;
  config.train = files.dataset;
  config.splat = files.reconstruction;
  config.camera = files.camera;
  config.select.k = k;
  config.select.strategies = {Strategy::kNone, Strategy::kRandom, Strategy::kPoseCompass};
  config.model.enabled = true;  // baseline, zero-shot difficulty, fine-tunes, predictions
  return config;
}

}  // namespace posecompass
