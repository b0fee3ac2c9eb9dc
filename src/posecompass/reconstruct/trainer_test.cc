// The training loop on small generated scenes: it learns, it stays under the
// cap, a resumed run writes the same bytes as an uninterrupted one, and the
// initialisations start where they say.
#include "posecompass/reconstruct/trainer.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <functional>
#include <random>
#include <string>

#include "posecompass/reconstruct/raster.h"
#include "posecompass/scene/scene_io.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/temp_folder.h"

namespace posecompass {
namespace {

Intrinsics Camera(int width, int height) {
  Intrinsics camera;
  camera.width = width;
  camera.height = height;
  camera.fx = camera.fy = 0.9 * width;
  camera.cx = 0.5 * width;
  camera.cy = 0.5 * height;
  return camera;
}

// world_from_cam at `eye` looking at the origin (OpenCV axes, y down).
Pose LookAtOrigin(const Eigen::Vector3d& eye) {
  const Eigen::Vector3d forward = (-eye).normalized();
  const Eigen::Vector3d right = forward.cross(Eigen::Vector3d(0, -1, 0)).normalized();
  const Eigen::Vector3d down = forward.cross(right);
  Eigen::Matrix3d r;
  r.col(0) = right;
  r.col(1) = down;
  r.col(2) = forward;
  Pose pose;
  pose.rotation = Eigen::Quaterniond(r);
  pose.translation = eye;
  return pose;
}

// A ground-truth scene of coloured blobs around the origin and its renders
// from a ring of views.
struct Problem {
  GaussianScene truth;
  TrainingViews train, test;
};

Problem MakeProblem(int views, int width, int height) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Problem p;
  p.truth.sh_degree = 0;
  p.truth.Resize(60);
  for (size_t i = 0; i < 60; ++i) {
    for (int a = 0; a < 3; ++a) {
      p.truth.positions[3 * i + a] = static_cast<float>(0.6 * u(rng));
      p.truth.log_scales[3 * i + a] = static_cast<float>(std::log(0.08 + 0.04 * u(rng)));
      p.truth.sh[3 * i + a] = static_cast<float>(1.2 * u(rng));
    }
    p.truth.rotations[4 * i] = 1.0f;
    p.truth.rotations[4 * i + 1] = p.truth.rotations[4 * i + 2] = p.truth.rotations[4 * i + 3] =
        0.0f;
    p.truth.opacity_logits[i] = 2.0f;
  }
  DifferentiableRasterizer raster;
  for (TrainingViews* set : {&p.train, &p.test}) {
    set->camera = Camera(width, height);
    const int n = set == &p.train ? views : 3;
    for (int v = 0; v < n; ++v) {
      const double angle = 2.0 * M_PI * (v + (set == &p.test ? 0.5 : 0.0)) / n;
      const Pose pose =
          LookAtOrigin(Eigen::Vector3d(2.5 * std::cos(angle), -0.4, 2.5 * std::sin(angle)));
      RasterImages images;
      raster.Forward(p.truth, 0, pose, set->camera, &images);
      set->poses.push_back(pose);
      set->images.push_back(images.rgb);
    }
  }
  return p;
}

double MeanPsnr(const GaussianScene& scene, const TrainingViews& views) {
  DifferentiableRasterizer raster;
  double sum = 0;
  for (size_t i = 0; i < views.poses.size(); ++i) {
    RasterImages images;
    raster.Forward(scene, scene.sh_degree, views.poses[i], views.camera, &images);
    sum += Psnr(images.rgb, views.images[i]);
  }
  return sum / static_cast<double>(views.poses.size());
}

TEST(ReconstructionTest, LearnsASmallSceneFromRandomPoints) {
  const Problem p = MakeProblem(16, 48, 36);
  ReconstructOptions options;
  options.iterations = 600;
  options.sh_degree = 1;
  options.max_gaussians = 2000;
  const InitialPoints points = RandomPointsInFrusta(p.train, 500, 1.5, 3.5, 1);
  const GaussianScene initial = GaussiansFromPoints(points, options.sh_degree);
  const double before = MeanPsnr(initial, p.test);
  Reconstruction training(p.train, initial, options);
  double last_psnr = 0;
  while (!training.done()) last_psnr = training.Step().psnr;
  const double after = MeanPsnr(training.scene(), p.test);
  EXPECT_GT(after, before + 6.0) << "test PSNR " << before << " -> " << after;
  EXPECT_GT(last_psnr, 20.0);
  EXPECT_LE(training.scene().size(), 2000u);
}

TEST(ReconstructionTest, DensificationStopsAtTheCap) {
  const Problem p = MakeProblem(8, 32, 24);
  ReconstructOptions options;
  options.iterations = 200;
  options.sh_degree = 0;
  options.max_gaussians = 250;
  options.densify_gradient_threshold = 1e-6;  // every Gaussian asks to densify
  const GaussianScene initial =
      GaussiansFromPoints(RandomPointsInFrusta(p.train, 200, 1.5, 3.5, 2), 0);
  Reconstruction training(p.train, initial, options);
  size_t largest = 0;
  while (!training.done()) largest = std::max(largest, training.Step().gaussians);
  EXPECT_LE(largest, 250u);
  EXPECT_GT(largest, 200u);
}

TEST(ReconstructionTest, AResumedRunWritesTheSameBytes) {
  const Problem p = MakeProblem(8, 32, 24);
  ReconstructOptions options;
  options.iterations = 80;  // schedules scaled: densify and reset within the run
  options.sh_degree = 2;
  options.max_gaussians = 600;
  options.seed = 7;
  const GaussianScene initial =
      GaussiansFromPoints(RandomPointsInFrusta(p.train, 300, 1.5, 3.5, 3), options.sh_degree);

  Reconstruction straight(p.train, initial, options);
  while (!straight.done()) straight.Step();

  TempFolder folder("posecompass-resume");
  const std::filesystem::path checkpoint = folder.path() / "run.checkpoint";
  {
    Reconstruction first(p.train, initial, options);
    for (int i = 0; i < 37; ++i) first.Step();
    first.SaveCheckpoint(checkpoint);
  }
  Reconstruction resumed(p.train, initial, options);
  resumed.LoadCheckpoint(checkpoint);
  EXPECT_EQ(resumed.iteration(), 37);
  while (!resumed.done()) resumed.Step();
  EXPECT_EQ(EncodePly(resumed.scene()), EncodePly(straight.scene()));
  EXPECT_NE(straight.scene().size(), initial.size());  // density control ran
}

// A 20-iteration run on a 4-view problem, saved after its first step to
// `run.checkpoint` in a temporary folder labelled `folder_label`.
struct SavedCheckpoint {
  Problem p = MakeProblem(4, 32, 24);
  ReconstructOptions options;
  GaussianScene initial = GaussiansFromPoints(RandomPointsInFrusta(p.train, 50, 1.5, 3.5, 4), 0);
  TempFolder folder;
  std::filesystem::path checkpoint;

  explicit SavedCheckpoint(const std::string& folder_label)
      : folder(folder_label), checkpoint(folder.path() / "run.checkpoint") {
    options.iterations = 20;
    options.sh_degree = 0;
    Reconstruction training(p.train, initial, options);
    training.Step();
    training.SaveCheckpoint(checkpoint);
  }
};

TEST(ReconstructionTest, CheckpointsOfOtherRunsOrCutShortAreRefused) {
  const SavedCheckpoint saved("posecompass-checkpoint");
  const auto& [p, options, initial, folder, checkpoint] = saved;

  ReconstructOptions other = options;
  other.seed = 1;
  Reconstruction different(p.train, initial, other);
  EXPECT_THROW(different.LoadCheckpoint(checkpoint), InputError);

  const std::string bytes = ReadTextFile(checkpoint);
  WriteFileAtomic(checkpoint, bytes.substr(0, bytes.size() / 2));
  Reconstruction same(p.train, initial, options);
  try {
    same.LoadCheckpoint(checkpoint);
    FAIL() << "a truncated checkpoint was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("run.checkpoint"), std::string::npos) << e.what();
  }
}

// The checkpoint names the whole camera and every pose exactly: another focal
// length, principal point or rotation is refused, while another thread count
// (which never changes the results) resumes.
TEST(ReconstructionTest, CheckpointsOfOtherCamerasOrPosesAreRefused) {
  const SavedCheckpoint saved("posecompass-checkpoint-views");
  const auto& [p, options, initial, folder, checkpoint] = saved;

  const auto refused = [&](const std::string& what,
                           const std::function<void(TrainingViews*)>& edit) {
    TrainingViews views = p.train;
    edit(&views);
    Reconstruction other(views, initial, options);
    EXPECT_THROW(other.LoadCheckpoint(checkpoint), InputError) << what;
  };
  refused("fx", [](TrainingViews* v) { v->camera.fx *= 1.05; });
  refused("fy", [](TrainingViews* v) { v->camera.fy *= 1.05; });
  refused("cx", [](TrainingViews* v) { v->camera.cx += 0.5; });
  refused("cy", [](TrainingViews* v) { v->camera.cy += 0.5; });
  refused("rotation", [](TrainingViews* v) {
    v->poses[1].rotation = v->poses[1].rotation *
                           Eigen::Quaterniond(Eigen::AngleAxisd(0.01, Eigen::Vector3d::UnitY()));
  });
  refused("translation by one ulp", [](TrainingViews* v) {
    double& x = v->poses[2].translation.x();
    x = std::nextafter(x, 10.0);
  });

  ReconstructOptions threads = options;
  threads.threads = options.threads + 1;
  Reconstruction resumed(p.train, initial, threads);
  EXPECT_NO_THROW(resumed.LoadCheckpoint(checkpoint));
  EXPECT_EQ(resumed.iteration(), 1);
}

TEST(ReconstructionTest, OptionsSerializeEveryFieldExactly) {
  const ReconstructOptions options;
  const std::string text = SerializeOptions(options);
  EXPECT_EQ(text.rfind("iterations=6000 ", 0), 0u) << text;
  EXPECT_NE(text.find(" position_lr_init=0.00016 "), std::string::npos) << text;
  EXPECT_NE(text.find(" background=0,0,0 "), std::string::npos) << text;
  EXPECT_EQ(text.substr(text.size() - 7), " seed=0") << text;
  ReconstructOptions near = options;
  near.scale_lr = std::nextafter(options.scale_lr, 1.0);  // one ulp away: another text
  EXPECT_NE(SerializeOptions(near), text);
  near = options;
  near.background[2] = 1.0f;
  EXPECT_NE(SerializeOptions(near), text);
}

TEST(InitialisationTest, RandomPointsLieInsideTheFrustaBetweenNearAndFar) {
  const Problem p = MakeProblem(6, 40, 30);
  const InitialPoints points = RandomPointsInFrusta(p.train, 400, 1.0, 3.0, 5);
  ASSERT_EQ(points.size(), 400u);
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d x(
        points.positions[3 * i], points.positions[3 * i + 1], points.positions[3 * i + 2]);
    bool inside = false;
    for (const Pose& pose : p.train.poses) {
      const Eigen::Vector3d c = pose.Inverse() * x;
      const double u = p.train.camera.fx * c.x() / c.z() + p.train.camera.cx;
      const double v = p.train.camera.fy * c.y() / c.z() + p.train.camera.cy;
      if (c.z() >= 1.0 - 1e-6 && c.z() <= 3.0 + 1e-6 && u >= 0 && u <= 40 && v >= 0 && v <= 30) {
        inside = true;
      }
    }
    EXPECT_TRUE(inside) << "point " << i;
  }
  EXPECT_THROW(RandomPointsInFrusta(p.train, 10, 2.0, 1.0, 5), InputError);
}

TEST(InitialisationTest, GaussiansFromPointsTakeTheNeighbourSpacingAndColour) {
  InitialPoints points;
  for (int x = 0; x < 5; ++x) {
    for (int y = 0; y < 5; ++y) {
      for (int z = 0; z < 5; ++z) {
        points.positions.insert(points.positions.end(), {0.1f * x, 0.1f * y, 0.1f * z});
        points.colors.insert(points.colors.end(), {1.0f, 0.5f, 0.0f});
      }
    }
  }
  const GaussianScene scene = GaussiansFromPoints(points, 1);
  ASSERT_EQ(scene.size(), 125u);
  // The centre point's three nearest neighbours sit at 0.1.
  const size_t centre = 2 * 25 + 2 * 5 + 2;
  EXPECT_NEAR(std::exp(scene.log_scales[3 * centre]), 0.1, 1e-5);
  const int k = scene.sh_coefficients();
  EXPECT_NEAR(0.5 + 0.28209479177387814 * scene.sh[(3 * centre + 0) * k], 1.0, 1e-6);
  EXPECT_NEAR(0.5 + 0.28209479177387814 * scene.sh[(3 * centre + 2) * k], 0.0, 1e-6);
  EXPECT_EQ(scene.sh[(3 * centre + 0) * k + 1], 0.0f);
  EXPECT_NEAR(1.0 / (1.0 + std::exp(-scene.opacity_logits[centre])), 0.1, 1e-6);
}

TEST(ReconstructionTest, SchedulesScaleWithTheIterations) {
  ReconstructOptions options;
  options.iterations = 30000;
  ReconstructSchedule s = ReconstructSchedule::For(options);
  EXPECT_EQ(s.sh_interval, 1000);
  EXPECT_EQ(s.densify_from, 500);
  EXPECT_EQ(s.densify_until, 15000);
  EXPECT_EQ(s.densify_interval, 100);
  EXPECT_EQ(s.opacity_reset_interval, 3000);
  options.iterations = 6000;
  s = ReconstructSchedule::For(options);
  EXPECT_EQ(s.sh_interval, 200);
  EXPECT_EQ(s.densify_until, 3000);
  EXPECT_EQ(s.densify_interval, 20);
  EXPECT_EQ(s.opacity_reset_interval, 600);
}

}  // namespace
}  // namespace posecompass
