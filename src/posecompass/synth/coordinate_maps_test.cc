// Coordinate maps for the pose head's pretraining: exact maps reproject onto
// their cell centres and are invalid where a ray leaves the scene; corruption
// noise follows its depth law and the dropped and outlier fractions are the
// requested ones; generated scenes keep every camera inside the room; all of
// it deterministic in the seed.
#include "posecompass/synth/coordinate_maps.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "posecompass/synth/texture.h"
#include "posecompass/util/error.h"

namespace posecompass {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;
using Eigen::Vector3f;

const Texture kGrey = UniformTexture(Vector3f(0.5f, 0.5f, 0.5f));

// The pixel position where p_in_world projects, and its view depth.
Vector2d Project(const Pose& world_from_cam,
                 const Intrinsics& camera,
                 const Vector3d& p_in_world,
                 double* depth = nullptr) {
  const Vector3d p = world_from_cam.Inverse() * p_in_world;
  if (depth != nullptr) *depth = p.z();
  return Vector2d(camera.fx * p.x() / p.z() + camera.cx, camera.fy * p.y() / p.z() + camera.cy);
}

bool SameBytes(const CoordinateMap& a, const CoordinateMap& b) {
  return a.cols == b.cols && a.rows == b.rows && a.cell == b.cell && a.size() == b.size() &&
         a.valid == b.valid &&
         std::memcmp(a.points.data(), b.points.data(), a.size() * sizeof(Vector3f)) == 0;
}

bool SameBytes(const Pose& a, const Pose& b) {
  return std::memcmp(a.rotation.coeffs().data(), b.rotation.coeffs().data(), 4 * sizeof(double)) ==
             0 &&
         std::memcmp(a.translation.data(), b.translation.data(), 3 * sizeof(double)) == 0;
}

MapCorruptionOptions NoCorruption() {
  MapCorruptionOptions options;
  options.noise_base = 0.0;
  options.noise_per_metre = 0.0;
  options.min_missing_fraction = options.max_missing_fraction = 0.0;
  options.min_outlier_fraction = options.max_outlier_fraction = 0.0;
  return options;
}

// A 320 x 240 view from one of the scene's training poses: a big exact map.
CoordinateMap BigExactMap(const PretrainingScene& scene, size_t pose, Intrinsics* camera) {
  *camera = scene.camera.Resized(320, 240);
  return ExactCoordinateMap(scene.scene, scene.training_poses[pose], *camera);
}

Box3d Grown(const Box3d& box, double margin) {
  return Box3d{box.min.array() - margin, box.max.array() + margin};
}

bool StrictlyInside(const Box3d& box, const Vector3d& p) {
  return (p.array() > box.min.array()).all() && (p.array() < box.max.array()).all();
}

TEST(CoordinateMaps, CellCentresSitAtEightCPlusFour) {
  // A wall at z = 4 filling the view of the identity camera.
  SyntheticScene wall;
  AddPatch(Vector3d(-100, -100, 4), Vector3d::UnitX(), Vector3d::UnitY(), 200, 200, kGrey, &wall);
  const Intrinsics camera{50, 60, 21, 13, 44, 26};  // 5 x 3 cells, the remainders dropped
  const CoordinateMap map = ExactCoordinateMap(wall, Pose::Identity(), camera);
  ASSERT_EQ(map.cols, 5);
  ASSERT_EQ(map.rows, 3);
  ASSERT_EQ(map.size(), 15u);
  for (int row = 0; row < map.rows; ++row) {
    for (int col = 0; col < map.cols; ++col) {
      const size_t i = map.Index(col, row);
      ASSERT_EQ(map.valid[i], 1);
      const Vector3d expected(4.0 * (8 * col + 4 - camera.cx) / camera.fx,
                              4.0 * (8 * row + 4 - camera.cy) / camera.fy,
                              4.0);
      EXPECT_LT((map.points[i].cast<double>() - expected).norm(), 1e-5) << col << ", " << row;
    }
  }
}

TEST(CoordinateMaps, ExactMapsReprojectOntoTheirCellCentres) {
  for (uint64_t seed = 0; seed < 6; ++seed) {
    const PretrainingScene scene = MakePretrainingScene(seed);
    for (size_t k = 0; k < scene.training_poses.size(); k += scene.training_poses.size() / 4) {
      const Pose& pose = scene.training_poses[k];
      const CoordinateMap map = ExactCoordinateMap(scene.scene, pose, scene.camera);
      ASSERT_EQ(map.cols, scene.camera.width / 8);
      ASSERT_EQ(map.rows, scene.camera.height / 8);
      EXPECT_EQ(map.CountValid(), map.size()) << "a closed room is seen everywhere";
      for (int row = 0; row < map.rows; ++row) {
        for (int col = 0; col < map.cols; ++col) {
          double depth = 0.0;
          const Vector2d pixel =
              Project(pose, scene.camera, map.points[map.Index(col, row)].cast<double>(), &depth);
          EXPECT_GT(depth, 0.1);
          EXPECT_LT((pixel - map.CellCentre(col, row)).norm(), 1e-3)
              << "seed " << seed << " pose " << k << " cell " << col << ", " << row;
        }
      }
    }
  }
}

TEST(CoordinateMaps, CellsWhoseRayLeavesAnOpenSceneAreInvalid) {
  SyntheticScene floor;  // z = 0, large
  AddPatch(
      Vector3d(-500, -500, 0), Vector3d::UnitX(), Vector3d::UnitY(), 1000, 1000, kGrey, &floor);
  Pose pose;  // 1 m up, looking along +x: right = -y, down = -z
  Eigen::Matrix3d world_from_cam;
  world_from_cam << Vector3d(0, -1, 0), Vector3d(0, 0, -1), Vector3d(1, 0, 0);
  pose.rotation = Eigen::Quaterniond(world_from_cam);
  pose.translation = Vector3d(0, 0, 1);
  const Intrinsics camera{40, 40, 32, 24, 64, 48};  // the horizon at v = 24, between cell rows
  const CoordinateMap map = ExactCoordinateMap(floor, pose, camera);
  for (int row = 0; row < map.rows; ++row) {
    for (int col = 0; col < map.cols; ++col) {
      const size_t i = map.Index(col, row);
      if (map.CellCentre(col, row).y() < camera.cy) {
        EXPECT_EQ(map.valid[i], 0) << "above the horizon";
        EXPECT_EQ(map.points[i], Vector3f::Zero());
      } else {
        ASSERT_EQ(map.valid[i], 1) << "below the horizon";
        EXPECT_NEAR(map.points[i].z(), 0.0f, 1e-6);
        EXPECT_LT(
            (Project(pose, camera, map.points[i].cast<double>()) - map.CellCentre(col, row)).norm(),
            1e-3);
      }
    }
  }
  EXPECT_EQ(map.CountValid(), map.size() / 2);
}

TEST(CoordinateMaps, CorruptionWithNothingToDoLeavesTheMapAsItWas) {
  const PretrainingScene scene = MakePretrainingScene(3);
  const Pose& pose = scene.training_poses[10];
  const CoordinateMap exact = ExactCoordinateMap(scene.scene, pose, scene.camera);
  CoordinateMap map = exact;
  CorruptCoordinateMap(NoCorruption(), pose, 99, &map);
  EXPECT_TRUE(SameBytes(map, exact));
}

TEST(CoordinateMaps, CorruptionNoiseGrowsWithDepthAsConfigured) {
  MapCorruptionOptions options = NoCorruption();
  options.noise_base = 0.01;
  options.noise_per_metre = 0.02;
  for (const double scale : {1.0, 2.0}) {
    options.min_noise_scale = options.max_noise_scale = scale;
    // Per-axis squared error over the expected variance, in depth bins.
    const std::vector<double> bin_edges = {0.0, 1.5, 3.0, 1e9};
    std::vector<double> ratio_sum(3, 0.0), squared_error(3, 0.0), count(3, 0.0);
    for (uint64_t seed = 0; seed < 8; ++seed) {
      const PretrainingScene scene = MakePretrainingScene(seed);
      Intrinsics camera;
      const CoordinateMap exact = BigExactMap(scene, 0, &camera);
      const Pose& pose = scene.training_poses[0];
      CoordinateMap map = exact;
      CorruptCoordinateMap(options, pose, seed, &map);
      ASSERT_EQ(map.valid, exact.valid);
      for (size_t i = 0; i < map.size(); ++i) {
        double depth = 0.0;
        Project(pose, camera, exact.points[i].cast<double>(), &depth);
        const double sigma = scale * (options.noise_base + options.noise_per_metre * depth);
        const double e2 = (map.points[i] - exact.points[i]).cast<double>().squaredNorm() / 3.0;
        const size_t bin = static_cast<size_t>(
            std::upper_bound(bin_edges.begin(), bin_edges.end(), depth) - bin_edges.begin() - 1);
        ratio_sum[bin] += e2 / (sigma * sigma);
        squared_error[bin] += e2;
        count[bin] += 1;
      }
    }
    for (size_t bin = 0; bin < 3; ++bin) {
      ASSERT_GT(count[bin], 2000) << "bin " << bin;
      EXPECT_NEAR(ratio_sum[bin] / count[bin], 1.0, 0.06) << "bin " << bin << " scale " << scale;
    }
    const double near_rms = std::sqrt(squared_error[0] / count[0]);
    const double far_rms = std::sqrt(squared_error[2] / count[2]);
    EXPECT_GT(far_rms, 1.5 * near_rms);
    EXPECT_GT(near_rms, scale * options.noise_base);
  }
}

// Cells dropped (valid in `exact`, not in `map`) and outliers (valid, moved).
struct Damage {
  size_t valid_before = 0;
  size_t dropped = 0;
  size_t outliers = 0;
  size_t outliers_from_map = 0;  // equal to another cell's exact point
};

Damage CountDamage(const CoordinateMap& exact, const CoordinateMap& map) {
  Damage damage;
  for (size_t i = 0; i < map.size(); ++i) {
    if (!exact.valid[i]) {
      EXPECT_EQ(map.valid[i], 0);
      continue;
    }
    ++damage.valid_before;
    if (!map.valid[i]) {
      EXPECT_EQ(map.points[i], Vector3f::Zero());
      ++damage.dropped;
    } else if (map.points[i] != exact.points[i]) {
      ++damage.outliers;
      damage.outliers_from_map +=
          std::count(exact.points.begin(), exact.points.end(), map.points[i]);
    }
  }
  return damage;
}

TEST(CoordinateMaps, CorruptionDropsAndMovesTheRequestedFractions) {
  const PretrainingScene scene = MakePretrainingScene(5);
  Intrinsics camera;
  const CoordinateMap exact = BigExactMap(scene, 20, &camera);
  for (const double blobs : {0.0, 1.0}) {
    for (const double from_map : {0.0, 1.0}) {
      MapCorruptionOptions options = NoCorruption();
      options.min_missing_fraction = options.max_missing_fraction = 0.3;
      options.min_outlier_fraction = options.max_outlier_fraction = 0.2;
      options.blob_probability = blobs;
      options.outlier_from_map_probability = from_map;
      CoordinateMap map = exact;
      CorruptCoordinateMap(options, scene.training_poses[20], 17, &map);
      const Damage damage = CountDamage(exact, map);
      const double n = static_cast<double>(damage.valid_before);
      EXPECT_NEAR(damage.dropped, 0.3 * n, 1.0);
      EXPECT_NEAR(damage.outliers, 0.2 * (n - damage.dropped), 1.0);
      if (from_map == 1.0) {
        EXPECT_EQ(damage.outliers_from_map, damage.outliers);
      } else {
        EXPECT_EQ(damage.outliers_from_map, 0u);  // uniform draws in a box
      }
    }
  }
}

TEST(CoordinateMaps, CorruptionFractionsAreDrawnPerSampleInTheirRanges) {
  const PretrainingScene scene = MakePretrainingScene(6);
  const Pose& pose = scene.training_poses[0];
  const CoordinateMap exact = ExactCoordinateMap(scene.scene, pose, scene.camera);
  MapCorruptionOptions options = NoCorruption();
  options.min_missing_fraction = 0.1;
  options.max_missing_fraction = 0.4;
  options.min_outlier_fraction = 0.05;
  options.max_outlier_fraction = 0.25;
  std::vector<double> missing, outliers;
  for (uint64_t seed = 0; seed < 60; ++seed) {
    CoordinateMap map = exact;
    CorruptCoordinateMap(options, pose, seed, &map);
    const Damage damage = CountDamage(exact, map);
    const double n = static_cast<double>(damage.valid_before);
    missing.push_back(damage.dropped / n);
    outliers.push_back(damage.outliers / (n - damage.dropped));
  }
  const auto [missing_lo, missing_hi] = std::minmax_element(missing.begin(), missing.end());
  const auto [outlier_lo, outlier_hi] = std::minmax_element(outliers.begin(), outliers.end());
  const double cell = 1.0 / static_cast<double>(exact.size()) + 1e-12;
  EXPECT_GE(*missing_lo, 0.1 - cell);
  EXPECT_LE(*missing_hi, 0.4 + cell);
  EXPECT_LT(*missing_lo, 0.15);
  EXPECT_GT(*missing_hi, 0.35);
  EXPECT_GE(*outlier_lo, 0.05 - 2 * cell);
  EXPECT_LE(*outlier_hi, 0.25 + 2 * cell);
  EXPECT_LT(*outlier_lo, 0.09);
  EXPECT_GT(*outlier_hi, 0.21);
}

// Adjacent (4-neighbour) pairs of dropped cells per dropped cell.
double DroppedPairsPerCell(const CoordinateMap& exact, const CoordinateMap& map) {
  const auto dropped = [&](int col, int row) {
    const size_t i = map.Index(col, row);
    return exact.valid[i] && !map.valid[i];
  };
  double pairs = 0.0, cells = 0.0;
  for (int row = 0; row < map.rows; ++row) {
    for (int col = 0; col < map.cols; ++col) {
      if (!dropped(col, row)) continue;
      cells += 1;
      pairs += (col + 1 < map.cols && dropped(col + 1, row)) +
               (row + 1 < map.rows && dropped(col, row + 1));
    }
  }
  return pairs / cells;
}

TEST(CoordinateMaps, BlobsDropSpatiallyCoherentCells) {
  const PretrainingScene scene = MakePretrainingScene(7);
  Intrinsics camera;
  const CoordinateMap exact = BigExactMap(scene, 0, &camera);
  MapCorruptionOptions options = NoCorruption();
  options.min_missing_fraction = options.max_missing_fraction = 0.15;
  for (const double blobs : {0.0, 1.0}) {
    options.blob_probability = blobs;
    double pairs = 0.0;
    for (uint64_t seed = 0; seed < 10; ++seed) {
      CoordinateMap map = exact;
      CorruptCoordinateMap(options, scene.training_poses[0], seed, &map);
      pairs += DroppedPairsPerCell(exact, map) / 10.0;
    }
    // Scattered: about 2 x 0.15 pairs per cell; discs of radius ~2.5: most
    // cells have a dropped right and lower neighbour.
    if (blobs == 1.0) {
      EXPECT_GT(pairs, 1.2);
    } else {
      EXPECT_LT(pairs, 0.5);
    }
  }
}

TEST(CoordinateMaps, WorldRotationsAreProperAndSpreadOverSo3) {
  Vector3d mean_up = Vector3d::Zero();
  constexpr int kScenes = 200;
  PretrainingSceneOptions options;
  options.min_frames = options.max_frames = 10;  // only the world frame matters here
  options.max_objects = 0;
  for (uint64_t seed = 0; seed < kScenes; ++seed) {
    const PretrainingScene scene = MakePretrainingScene(seed, options);
    const Eigen::Matrix3d r = scene.world_from_room.RotationMatrix();
    EXPECT_LT((r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_NEAR(r.determinant(), 1.0, 1e-12);
    mean_up += r.col(2) / kScenes;
    EXPECT_LE(scene.world_from_room.translation.cwiseAbs().maxCoeff(), options.max_world_offset);
  }
  EXPECT_LT(mean_up.norm(), 0.15) << "the room's up axis points everywhere";
  const Pose a = MakePretrainingScene(1, options).world_from_room;
  const Pose b = MakePretrainingScene(2, options).world_from_room;
  EXPECT_GT(GeodesicAngle(a.rotation, b.rotation), 1e-3);
  EXPECT_GT((a.translation - b.translation).norm(), 1e-3);
}

TEST(CoordinateMaps, PretrainingScenesKeepTheTrainingCamerasInsideTheRoom) {
  const PretrainingSceneOptions options;
  size_t objects = 0;
  for (uint64_t seed = 0; seed < 40; ++seed) {
    const PretrainingScene scene = MakePretrainingScene(seed, options);
    const Pose room_from_world = scene.world_from_room.Inverse();
    // The scene is the room moved into the world frame.
    const Box3d loose = Grown(scene.room, 1e-9);
    for (const TexturedPatch& patch : scene.scene.patches) {
      EXPECT_TRUE(StrictlyInside(loose, room_from_world * patch.origin));
    }
    const Vector3d size = scene.room.max - scene.room.min;
    EXPECT_GE(size.x(), options.min_room_size);
    EXPECT_LE(size.y(), options.max_room_size);
    EXPECT_GE(size.z(), options.min_room_height);
    EXPECT_LE(size.z(), options.max_room_height);
    EXPECT_LE(scene.objects.size(), static_cast<size_t>(options.max_objects));
    EXPECT_EQ(scene.scene.patches.size(), 6 + 5 * scene.objects.size());
    objects += scene.objects.size();

    ASSERT_GE(scene.training_poses.size(), static_cast<size_t>(options.min_frames));
    ASSERT_LE(scene.training_poses.size(), static_cast<size_t>(options.max_frames));
    const Box3d inner = Grown(scene.room, -options.wall_margin + 1e-9);
    Vector3d mean = Vector3d::Zero();
    for (const Pose& pose : scene.training_poses) {
      const Vector3d centre = room_from_world * pose.translation;
      EXPECT_TRUE(StrictlyInside(inner, centre)) << "seed " << seed;
      for (const Box3d& object : scene.objects) {
        EXPECT_FALSE(StrictlyInside(Grown(object, options.object_clearance), centre));
      }
      mean += pose.translation / static_cast<double>(scene.training_poses.size());
    }
    EXPECT_LT((scene.mean_t - mean).norm(), 1e-9);
    EXPECT_EQ(scene.sigma_t, ComputeSigmaT(scene.training_poses));
    EXPECT_GT(scene.sigma_t, 0.2);

    const Intrinsics& camera = scene.camera;
    EXPECT_TRUE(std::count(options.image_sizes.begin(),
                           options.image_sizes.end(),
                           Eigen::Vector2i(camera.width, camera.height)) == 1);
    const double hfov_deg = 2.0 * std::atan(0.5 * camera.width / camera.fx) * 180.0 / M_PI;
    EXPECT_GE(hfov_deg, options.min_hfov_deg - 1e-9);
    EXPECT_LE(hfov_deg, options.max_hfov_deg + 1e-9);
    EXPECT_LE(std::abs(camera.cx - 0.5 * camera.width),
              options.principal_point_jitter * camera.width + 1e-9);
    EXPECT_LE(std::abs(camera.cy - 0.5 * camera.height),
              options.principal_point_jitter * camera.height + 1e-9);
  }
  EXPECT_GT(objects, 40u) << "most scenes furnish their room";
}

// The object-centric and street kinds: cameras inside their region and out of
// every box, looking at the geometry (most cells of a training view hit it,
// at the distances the kind promises), the object kind's views aimed at the
// cluster; deterministic in the seed.
TEST(CoordinateMaps, ObjectAndStreetScenesLookAtTheirGeometryFromTheirRegion) {
  for (const SceneKind kind : {SceneKind::kObject, SceneKind::kStreet}) {
    PretrainingSceneOptions options;
    options.kind = kind;
    options.min_frames = 40;
    options.max_frames = 80;
    std::vector<double> valid_fractions;
    std::vector<double> depths;
    for (uint64_t seed = 0; seed < 20; ++seed) {
      const PretrainingScene scene = MakePretrainingScene(seed, options);
      SCOPED_TRACE(std::string(SceneKindName(kind)) + " seed " + std::to_string(seed));
      EXPECT_EQ(scene.kind, kind);
      EXPECT_EQ(scene.scene.patches.size(), 1 + 5 * scene.objects.size());  // ground + boxes
      ASSERT_GE(scene.training_poses.size(), 40u);
      const Pose room_from_world = scene.world_from_room.Inverse();
      const Box3d inner = Grown(scene.room, -options.wall_margin + 1e-9);
      for (size_t i = 0; i < scene.training_poses.size(); ++i) {
        const Pose pose = room_from_world * scene.training_poses[i];
        EXPECT_TRUE(StrictlyInside(inner, pose.translation)) << "pose " << i;
        for (const Box3d& box : scene.objects) {
          EXPECT_FALSE(StrictlyInside(Grown(box, 0.3), pose.translation)) << "pose " << i;
        }
        if (kind == SceneKind::kObject) {  // aimed at the cluster about the z axis
          const Vector3d forward = pose.RotationMatrix().col(2);
          const Vector3d to_axis = Vector3d(0, 0, 0.5) - pose.translation;
          EXPECT_GT(forward.dot(to_axis.normalized()), std::cos(40.0 * M_PI / 180.0))
              << "pose " << i;
        }
        if (i % 10 != 0) continue;
        const CoordinateMap map =
            ExactCoordinateMap(scene.scene, scene.training_poses[i], scene.camera);
        valid_fractions.push_back(static_cast<double>(map.CountValid()) / map.size());
        for (size_t c = 0; c < map.size(); ++c) {
          if (map.valid[c]) {
            depths.push_back(
                (map.points[c].cast<double>() - scene.training_poses[i].translation).norm());
          }
        }
      }
    }
    std::sort(valid_fractions.begin(), valid_fractions.end());
    std::sort(depths.begin(), depths.end());
    const double median_valid = valid_fractions[valid_fractions.size() / 2];
    const double median_depth = depths[depths.size() / 2];
    SCOPED_TRACE(SceneKindName(kind));
    EXPECT_GT(median_valid, 0.4);
    EXPECT_LE(median_valid, 1.0);
    if (kind == SceneKind::kObject) {
      EXPECT_GT(median_depth, 1.0);
      EXPECT_LT(median_depth, 15.0);
    } else {  // outdoors: metres to tens of metres, the sky empty
      EXPECT_GT(median_depth, 5.0);
      EXPECT_LT(median_depth, 60.0);
      EXPECT_LT(valid_fractions.front(), 0.95);
    }
    // Queries stay in the region and out of the boxes too.
    const PretrainingScene scene = MakePretrainingScene(3, options);
    const Pose room_from_world = scene.world_from_room.Inverse();
    for (uint64_t k = 0; k < 40; ++k) {
      const HeadSample sample = MakeHeadSample(scene, k);
      const Vector3d centre = room_from_world * sample.world_from_cam.translation;
      EXPECT_TRUE(StrictlyInside(Grown(scene.room, 1e-9), centre));
    }
    // Deterministic in the seed, another seed another scene.
    const PretrainingScene a = MakePretrainingScene(7, options);
    const PretrainingScene b = MakePretrainingScene(7, options);
    const PretrainingScene c = MakePretrainingScene(8, options);
    ASSERT_EQ(a.training_poses.size(), b.training_poses.size());
    for (size_t i = 0; i < a.training_poses.size(); ++i) {
      EXPECT_TRUE(SameBytes(a.training_poses[i], b.training_poses[i]));
    }
    EXPECT_TRUE(SameBytes(MakeHeadSample(a, 1).map, MakeHeadSample(b, 1).map));
    EXPECT_NE(a.sigma_t, c.sigma_t);
  }
  EXPECT_EQ(ParseSceneKind("street"), SceneKind::kStreet);
  EXPECT_EQ(ParseSceneKind(SceneKindName(SceneKind::kObject)), SceneKind::kObject);
  EXPECT_THROW(ParseSceneKind("forest"), InputError);
}

// Checks that every sample of 10 scenes keeps its camera inside the room and
// out of the objects; returns the mean distance of a sample's centre to the
// nearest training centre, in sigma_t.
double CheckHeadSamples(const HeadSampleOptions& options) {
  double mean_offset = 0.0;
  int samples = 0;
  for (uint64_t seed = 0; seed < 10; ++seed) {
    const PretrainingScene scene = MakePretrainingScene(seed);
    const Pose room_from_world = scene.world_from_room.Inverse();
    const Box3d inner = Grown(scene.room, -options.wall_margin + 1e-9);
    for (uint64_t k = 0; k < 40; ++k) {
      const HeadSample sample = MakeHeadSample(scene, 1000 * seed + k, options);
      const Vector3d centre = room_from_world * sample.world_from_cam.translation;
      EXPECT_TRUE(StrictlyInside(inner, centre)) << "scene " << seed << " sample " << k;
      for (const Box3d& object : scene.objects) {
        EXPECT_FALSE(StrictlyInside(Grown(object, options.wall_margin - 1e-9), centre))
            << "scene " << seed << " sample " << k;
      }
      double nearest = std::numeric_limits<double>::infinity();
      for (const Pose& pose : scene.training_poses) {
        nearest = std::min(nearest, (pose.translation - sample.world_from_cam.translation).norm());
      }
      mean_offset += nearest / scene.sigma_t;
      ++samples;
      EXPECT_EQ(sample.map.cols, scene.camera.width / 8);
      EXPECT_EQ(sample.map.rows, scene.camera.height / 8);
      const size_t most_dropped = static_cast<size_t>(
          std::llround(options.corruption.max_missing_fraction * sample.map.size()));
      EXPECT_GE(sample.map.CountValid(), sample.map.size() - most_dropped);
    }
  }
  return mean_offset / samples;
}

TEST(CoordinateMaps, HeadSamplesStayInsideTheRoomNearTheTrainingPath) {
  const double mean_offset = CheckHeadSamples(HeadSampleOptions{});
  EXPECT_GT(mean_offset, 0.05) << "queries are not the training poses";
  EXPECT_LT(mean_offset, 1.0) << "queries stay near the path";
  HeadSampleOptions wide;  // offsets that often reach walls and objects
  wide.offset_sigma = 3.0;
  CheckHeadSamples(wide);
}

TEST(CoordinateMaps, EverythingIsDeterministicInTheSeed) {
  const PretrainingScene a = MakePretrainingScene(11);
  const PretrainingScene b = MakePretrainingScene(11);
  const PretrainingScene other = MakePretrainingScene(12);
  ASSERT_EQ(a.scene.patches.size(), b.scene.patches.size());
  for (size_t i = 0; i < a.scene.patches.size(); ++i) {
    const TexturedPatch& p = a.scene.patches[i];
    const TexturedPatch& q = b.scene.patches[i];
    EXPECT_EQ(std::memcmp(p.origin.data(), q.origin.data(), 3 * sizeof(double)), 0);
    EXPECT_EQ(std::memcmp(p.u_axis.data(), q.u_axis.data(), 3 * sizeof(double)), 0);
    EXPECT_EQ(std::memcmp(p.v_axis.data(), q.v_axis.data(), 3 * sizeof(double)), 0);
    EXPECT_EQ(p.width, q.width);
    EXPECT_EQ(p.height, q.height);
  }
  ASSERT_EQ(a.training_poses.size(), b.training_poses.size());
  for (size_t i = 0; i < a.training_poses.size(); ++i) {
    EXPECT_TRUE(SameBytes(a.training_poses[i], b.training_poses[i]));
  }
  EXPECT_EQ(a.sigma_t, b.sigma_t);
  EXPECT_EQ(a.camera.fx, b.camera.fx);
  EXPECT_EQ(a.camera.cx, b.camera.cx);
  EXPECT_FALSE(SameBytes(a.world_from_room, other.world_from_room));
  EXPECT_NE(a.sigma_t, other.sigma_t);

  const HeadSample s = MakeHeadSample(a, 5);
  const HeadSample t = MakeHeadSample(b, 5);
  const HeadSample u = MakeHeadSample(a, 6);
  EXPECT_TRUE(SameBytes(s.map, t.map));
  EXPECT_TRUE(SameBytes(s.world_from_cam, t.world_from_cam));
  EXPECT_FALSE(SameBytes(s.world_from_cam, u.world_from_cam));
  EXPECT_FALSE(SameBytes(s.map, u.map));
  // The corruption alone: another seed, another map.
  CoordinateMap c = ExactCoordinateMap(a.scene, a.training_poses[0], a.camera);
  CoordinateMap d = c;
  CoordinateMap e = c;
  CorruptCoordinateMap(MapCorruptionOptions{}, a.training_poses[0], 1, &c);
  CorruptCoordinateMap(MapCorruptionOptions{}, a.training_poses[0], 1, &d);
  CorruptCoordinateMap(MapCorruptionOptions{}, a.training_poses[0], 2, &e);
  EXPECT_TRUE(SameBytes(c, d));
  EXPECT_FALSE(SameBytes(c, e));
}

template <typename Options>
void ExpectRejected(const std::vector<std::function<void(Options*)>>& breakers) {
  EXPECT_NO_THROW(Options{}.Check());
  for (size_t i = 0; i < breakers.size(); ++i) {
    Options options;
    breakers[i](&options);
    EXPECT_THROW(options.Check(), InputError) << "case " << i;
  }
}

TEST(CoordinateMaps, ChecksRejectBadOptions) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  using C = MapCorruptionOptions;
  ExpectRejected<C>({
      [](C* o) { o->noise_base = -0.01; },
      [nan](C* o) { o->noise_per_metre = nan; },
      [](C* o) { o->min_noise_scale = 3.0; },  // above max
      [](C* o) { o->min_missing_fraction = -0.1; },
      [](C* o) { o->max_missing_fraction = 1.5; },
      [](C* o) { o->min_outlier_fraction = 0.5; },  // above max
      [](C* o) { o->blob_probability = 2.0; },
      [](C* o) { o->outlier_from_map_probability = -1.0; },
      [](C* o) { o->blob_radius_cells = 0.0; },
      [](C* o) { o->outlier_margin = -1.0; },
  });
  using P = PretrainingSceneOptions;
  ExpectRejected<P>({
      [](P* o) { o->min_room_size = 0.0; },
      [](P* o) { o->max_room_size = 2.0; },  // below min
      [nan](P* o) { o->max_room_height = nan; },
      [](P* o) { o->wall_margin = 1.2; },  // nothing left between the margins
      [](P* o) { o->min_objects = -1; },
      [](P* o) { o->max_objects = -1; },
      [](P* o) { o->min_object_size = 0.0; },
      [](P* o) { o->object_clearance = -0.1; },
      [](P* o) { o->min_frames = 1; },
      [](P* o) { o->max_frames = 50; },          // below min
      [](P* o) { o->min_camera_height = 2.0; },  // above max
      [](P* o) { o->max_world_offset = -1.0; },
      [](P* o) { o->max_hfov_deg = 180.0; },
      [](P* o) { o->image_sizes.clear(); },
      [](P* o) {
        o->image_sizes.push_back({0, 96});
      },
      [](P* o) { o->principal_point_jitter = 0.7; },
  });
  using O = PretrainingSceneOptions;  // the other kinds' options, checked with their kind
  ExpectRejected<O>({
      [](O* o) {
        o->kind = SceneKind::kObject;
        o->object.min_objects = 0;
      },
      [](O* o) {
        o->kind = SceneKind::kObject;
        o->object.max_orbit_radius = 1.0;  // below min
      },
      [](O* o) {
        o->kind = SceneKind::kObject;
        o->object.spiral_probability = 1.5;
      },
      [](O* o) {
        o->kind = SceneKind::kStreet;
        o->street.min_street_width = 2.0;
      },
      [nan](O* o) {
        o->kind = SceneKind::kStreet;
        o->street.max_building_height = nan;
      },
  });
  using H = HeadSampleOptions;
  ExpectRejected<H>({
      [](H* o) { o->cell = 0; },
      [](H* o) { o->offset_sigma = -1.0; },
      [nan](H* o) { o->angle_sigma_deg = nan; },
      [](H* o) { o->wall_margin = -0.1; },
      [](H* o) { o->corruption.max_outlier_fraction = 2.0; },
  });
  const PretrainingScene scene = MakePretrainingScene(0);
  EXPECT_THROW(ExactCoordinateMap(scene.scene, Pose::Identity(), scene.camera, 0), InputError);
  EXPECT_THROW(ExactCoordinateMap(scene.scene, Pose::Identity(), Intrinsics{}), InputError);
  HeadSampleOptions bad;
  bad.corruption.noise_base = -1.0;
  EXPECT_THROW(MakeHeadSample(scene, 0, bad), InputError);
  CoordinateMap map = ExactCoordinateMap(scene.scene, scene.training_poses[0], scene.camera);
  EXPECT_THROW(CorruptCoordinateMap(bad.corruption, scene.training_poses[0], 0, &map), InputError);
}

}  // namespace
}  // namespace posecompass
