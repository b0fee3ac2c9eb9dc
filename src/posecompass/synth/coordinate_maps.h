// Procedural pretraining samples for the map-relative regressor's
// scene-agnostic pose head (DESIGN §7): scene-coordinate maps (one 3D world
// point per 8x8 pixel cell) of random rooms seen from known poses, corrupted
// the way a scene-coordinate network's output is (depth-dependent noise,
// outliers, missing cells), with each scene's world frame turned and moved at
// random because dataset world frames are arbitrary. Pure Eigen: the head
// (regressor module) turns the samples into tokens.
//
// Everything is a deterministic function of its seed (CounterRng streams).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "posecompass/geometry/camera.h"
#include "posecompass/geometry/pose.h"
#include "posecompass/synth/synthetic_scene.h"

namespace posecompass {

// The side of a coordinate map's cell, pixels: the map-relative regressor's
// one cell size (its head reads maps of (width / kMapCell) x (height / kMapCell)
// cells, so its inputs are multiples of it).
inline constexpr int kMapCell = 8;

// The 3D world point seen at each cell of an image: cell (col, row) covers
// pixels [cell * col, cell * (col + 1)) x [cell * row, cell * (row + 1)) and
// its centre is pixel position (cell * col + cell / 2, cell * row + cell / 2)
// (pixel (0, 0) covers [0, 1) x [0, 1)).
struct CoordinateMap {
  int cols = 0;                         // cells across: floor(image width / cell)
  int rows = 0;                         // cells down: floor(image height / cell)
  int cell = kMapCell;                  // side of a cell, pixels
  std::vector<Eigen::Vector3f> points;  // [rows * cols] row-major, world frame, metres; 0: invalid
  std::vector<uint8_t> valid;           // [rows * cols] row-major; 1: a scene point, 0: missing

  size_t size() const { return points.size(); }
  // Index of cell (col, row) in `points` and `valid`.
  size_t Index(int col, int row) const { return static_cast<size_t>(row) * cols + col; }
  // The pixel position of the centre of cell (col, row).
  Eigen::Vector2d CellCentre(int col, int row) const {
    return Eigen::Vector2d(cell * col + 0.5 * cell, cell * row + 0.5 * cell);
  }
  // Number of valid cells.
  size_t CountValid() const;
};

// The exact map of `scene` (its frame = world) from world_from_cam (OpenCV
// axes): the first hit of the ray through each cell centre (CastRay), invalid
// where the ray hits nothing. Throws InputError for a bad camera or cell < 1.
CoordinateMap ExactCoordinateMap(const SyntheticScene& scene,
                                 const Pose& world_from_cam,
                                 const Intrinsics& camera,
                                 int cell = kMapCell);

// Errors like a scene-coordinate network's. Fractions are drawn per sample,
// uniformly in [min_, max_]; they count cells, not expected values: a
// fraction f of n cells is round(f * n) cells.
struct MapCorruptionOptions {
  // Gaussian noise on every valid, non-outlier point, independent per axis
  // with std sigma = noise_scale * (noise_base + noise_per_metre * depth),
  // depth the point's view-space z (metres; negative depths count as 0).
  double noise_base = 0.01;       // metres
  double noise_per_metre = 0.01;  // metres of std per metre of depth
  double min_noise_scale = 0.5;   // noise_scale drawn per sample in [min, max]; 1, 1: as given
  double max_noise_scale = 2.0;

  // Missing cells: this fraction of the input's valid cells is set invalid
  // (point 0), done first.
  double min_missing_fraction = 0.0;
  double max_missing_fraction = 0.3;
  // Chance that a sample's missing cells come as spatially coherent blobs
  // (discs around random valid cells, like a textureless region a network
  // gives up on) rather than scattered independently.
  double blob_probability = 0.5;
  double blob_radius_cells = 2.5;  // mean disc radius, cells (each drawn in [0.5, 1.5] x this)

  // Outliers: this fraction of the cells still valid after dropping gets a
  // point from elsewhere, still flagged valid.
  double min_outlier_fraction = 0.0;
  double max_outlier_fraction = 0.3;
  // Chance that an outlier copies another cell's (exact) point; otherwise it
  // is uniform in the box of the input's valid points grown by outlier_margin.
  double outlier_from_map_probability = 0.5;
  double outlier_margin = 0.5;  // metres

  // Throws InputError unless every field is finite, scales, noises and radii
  // are >= 0 (blob radius > 0), fractions and probabilities lie in [0, 1] and
  // each min_ <= its max_.
  void Check() const;
};

// Corrupts `map` in place, deterministically in `seed`; world_from_cam is the
// pose the map was seen from (for the depths). Invalid cells stay invalid.
void CorruptCoordinateMap(const MapCorruptionOptions& options,
                          const Pose& world_from_cam,
                          uint64_t seed,
                          CoordinateMap* map);

// The kinds of generated scene the head is pretrained on (DESIGN §7): a
// furnished room seen from a hand-held path inside it; an object-centric
// capture (a cluster of boxes on a ground plane, cameras on a ring or a
// spiral looking inward, a few far boxes behind); an outdoor street or
// facade (buildings along one or both sides of a straight street, the camera
// moving forward along it, 5-50 m from the geometry, the sky empty).
enum class SceneKind { kRoom, kObject, kStreet };
// "room", "object", "street".
const char* SceneKindName(SceneKind kind);
// The kind named `name`; throws InputError naming the accepted names otherwise.
SceneKind ParseSceneKind(const std::string& name);

// The object-centric kind (SceneKind::kObject), its own frame z up, the
// cluster about the origin on the ground plane z = 0.
struct ObjectSceneOptions {
  double min_cluster_radius = 0.3;  // the boxes' centres lie within it, metres
  double max_cluster_radius = 1.5;
  int min_objects = 1;  // boxes of the cluster
  int max_objects = 5;
  double min_object_size = 0.2;  // each edge uniform in [min, max], metres
  double max_object_size = 1.5;
  // The cameras' distance from the cluster's axis (at least the cluster
  // radius + the largest object + 0.5 m) and their height above the ground.
  double min_orbit_radius = 1.5;
  double max_orbit_radius = 8.0;
  double min_orbit_height = 0.4;
  double max_orbit_height = 3.0;
  double spiral_probability = 0.5;  // a spiral between two heights; else a ring at one
  // Boxes far behind the orbit (1.5-3 orbit radii from the axis), seen behind the cluster.
  int min_backdrop = 0;
  int max_backdrop = 6;

  void Check() const;
};

// The street kind (SceneKind::kStreet), its own frame z up, the street along x.
struct StreetSceneOptions {
  double min_street_width = 10.0;  // facade to facade, metres
  double max_street_width = 40.0;
  double min_building_height = 5.0;  // metres
  double max_building_height = 25.0;
  double min_path_length = 20.0;  // the camera's forward run along the street, metres
  double max_path_length = 80.0;
  double min_camera_height = 1.2;  // metres above the street
  double max_camera_height = 3.0;
  double single_side_probability = 0.3;  // buildings on one side only: a facade

  void Check() const;
};

struct PretrainingSceneOptions {
  SceneKind kind = SceneKind::kRoom;
  ObjectSceneOptions object;  // kObject
  StreetSceneOptions street;  // kStreet

  // kRoom: the room, [-x/2, x/2] x [-y/2, y/2] x [0, z] in its own frame (z up);
  // each side drawn uniformly in its range, metres.
  double min_room_size = 3.0;  // x and y
  double max_room_size = 10.0;
  double min_room_height = 2.4;  // z
  double max_room_height = 3.5;

  // Boxes standing on the floor, count uniform in [min, max]; a box that
  // would come within object_clearance of a training camera centre is
  // dropped, so small rooms may get fewer.
  int min_objects = 0;
  int max_objects = 6;
  double min_object_size = 0.3;   // each edge uniform in [min, max], metres (height capped
  double max_object_size = 1.8;   // at the room height minus wall_margin)
  double object_clearance = 0.5;  // metres

  // The hand-held training trajectory (GenerateHandheldTrajectory), fit to the room.
  int min_frames = 100;
  int max_frames = 400;
  double wall_margin = 0.3;  // least distance of a camera centre from walls, floor, ceiling, metres
  double min_camera_height = 1.0;  // mean height of the path above the floor, uniform, metres
  double max_camera_height = 1.7;

  // The world frame: the room turned by a uniformly random rotation, then
  // moved by an offset uniform in [-max_world_offset, max_world_offset] per axis.
  double max_world_offset = 3.0;  // metres

  // The camera: a size from image_sizes, square pixels, a horizontal field of
  // view uniform in [min, max], the principal point off the image centre by
  // up to principal_point_jitter x the size, per axis.
  std::vector<Eigen::Vector2i> image_sizes = {
      {160, 120}, {128, 96}, {160, 96}};  // width, height, px
  double min_hfov_deg = 45.0;
  double max_hfov_deg = 75.0;
  double principal_point_jitter = 0.03;  // fraction of width / height

  // Throws InputError for non-finite or non-positive sizes, min > max, wall
  // margins that leave less than 0.1 m inside the smallest room, fewer than 2
  // frames, fields of view outside [1, 170] degrees, no image size or a
  // non-positive one, a principal point jitter outside [0, 0.5].
  void Check() const;
};

// One generated scene for pretraining. The world frame is world_from_room
// applied to the room frame of `room` and `objects`.
struct PretrainingScene {
  SceneKind kind = SceneKind::kRoom;
  SyntheticScene scene;  // world frame
  Pose world_from_room;  // the random world rotation and offset
  // The region camera centres are kept in, room frame, metres: the room's
  // inside (kRoom), or a box about the orbit (kObject) or along the street
  // between the facades (kStreet).
  Box3d room;
  std::vector<Box3d> objects;                        // the boxes cameras keep out of, room frame
  std::vector<Pose> training_poses;                  // world_from_cam, world frame
  Eigen::Vector3d mean_t = Eigen::Vector3d::Zero();  // mean training camera centre, world frame
  double sigma_t = 0.0;                              // ComputeSigmaT(training_poses), metres
  Intrinsics camera;
};

// A random scene of options.kind, its world frame, training trajectory and
// camera from `seed` (a room's draws are those of the room-only generator
// before the other kinds were added). Throws InputError for bad options.
// About 0.15 ms for a room.
PretrainingScene MakePretrainingScene(uint64_t seed, const PretrainingSceneOptions& options = {});

struct HeadSampleOptions {
  int cell = kMapCell;  // map cell side, pixels
  // The query: a random training pose perturbed (PerturbPose) by an offset
  // Gaussian per axis with std offset_sigma x sigma_t, its centre clamped into
  // the room (wall_margin) and redrawn when it falls in an object grown by
  // wall_margin (after 8 such draws the training centre itself is kept), and
  // the three angles Gaussian with std angle_sigma_deg.
  double offset_sigma = 0.5;  // in units of the scene's sigma_t
  double angle_sigma_deg = 10.0;
  double wall_margin = 0.3;  // metres
  MapCorruptionOptions corruption;

  // Throws InputError for cell < 1, negative or non-finite sigmas or margin,
  // and bad corruption options.
  void Check() const;
};

// A pretraining sample: a map and the pose the head should regress.
struct HeadSample {
  CoordinateMap map;    // corrupted, from world_from_cam through scene.camera
  Pose world_from_cam;  // world frame
};

// A query pose near the training path and its corrupted exact map,
// deterministic in `seed`. About 0.1 ms for a 20 x 15 map (300 rays).
HeadSample MakeHeadSample(const PretrainingScene& scene,
                          uint64_t seed,
                          const HeadSampleOptions& options = {});

}  // namespace posecompass
