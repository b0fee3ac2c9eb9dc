#include "posecompass/synth/coordinate_maps.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>

#include "posecompass/synth/ray_cast.h"
#include "posecompass/synth/texture.h"
#include "posecompass/synth/trajectory.h"
#include "posecompass/util/error.h"
#include "posecompass/util/random.h"

namespace posecompass {

using Eigen::Vector3d;
using Eigen::Vector3f;

namespace {

constexpr double kDegree = std::numbers::pi / 180.0;

// CounterRng stream keys, one per use, so that a change to one stage leaves
// the draws of the others as they were.
constexpr uint64_t kCorruptionStream = 0x636f7272;  // "corr"
constexpr uint64_t kSceneStream = 0x7363656e;       // "scen"
constexpr uint64_t kSampleStream = 0x73616d70;      // "samp"
// (Appended to, never reordered: the room's draws stay those of before.)
enum Substream : uint64_t {
  kFractions,
  kDropped,
  kOutliers,
  kNoise,
  kRoom,
  kObjects,
  kWorld,
  kLayout,  // the object and street kinds' geometry
  kPath,    // their camera paths
};

double Uniform(CounterRng* rng, double lo, double hi) {
  return lo + (hi - lo) * rng->NextUniform();
}

// Standard normal draws by Box-Muller, both branches used: written out
// because std::normal_distribution differs between standard libraries.
class NormalDraws {
 public:
  explicit NormalDraws(const CounterRng& rng) : rng_(rng) {}
  double Next() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double u1 = 1.0 - rng_.NextUniform();  // (0, 1]: the log stays finite
    const double angle = 2.0 * std::numbers::pi * rng_.NextUniform();
    const double radius = std::sqrt(-2.0 * std::log(u1));
    spare_ = radius * std::sin(angle);
    has_spare_ = true;
    return radius * std::cos(angle);
  }
  Vector3d Next3() {
    const double x = Next();
    const double y = Next();
    return Vector3d(x, y, Next());
  }

 private:
  CounterRng rng_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

// round(fraction * n), the number of cells a fraction stands for.
size_t CountOf(double fraction, size_t n) {
  return std::min(n, static_cast<size_t>(std::llround(fraction * static_cast<double>(n))));
}

// Moves `count` uniformly chosen elements of `cells` to its front (a partial
// Fisher-Yates shuffle).
void ChooseFront(size_t count, CounterRng* rng, std::vector<uint32_t>* cells) {
  for (size_t i = 0; i < count; ++i) {
    const size_t j = i + rng->NextBelow(cells->size() - i);
    std::swap((*cells)[i], (*cells)[j]);
  }
}

void Invalidate(size_t index, CoordinateMap* map) {
  map->valid[index] = 0;
  map->points[index] = Vector3f::Zero();
}

// Drops `count` valid cells as discs around random valid cells until that
// many are gone (the last disc cut short).
void DropBlobs(size_t count,
               double mean_radius,
               const std::vector<uint32_t>& valid_cells,
               CounterRng* rng,
               CoordinateMap* map) {
  std::vector<uint32_t> centres = valid_cells;
  size_t dropped = 0;
  while (dropped < count) {
    // Some valid cell is left while dropped < count <= the valid cells.
    const size_t k = rng->NextBelow(centres.size());
    const uint32_t centre = centres[k];
    if (!map->valid[centre]) {
      centres[k] = centres.back();
      centres.pop_back();
      continue;
    }
    const double radius = mean_radius * (0.5 + rng->NextUniform());
    const int reach = static_cast<int>(std::ceil(radius));
    const int centre_col = static_cast<int>(centre % static_cast<uint32_t>(map->cols));
    const int centre_row = static_cast<int>(centre / static_cast<uint32_t>(map->cols));
    for (int row = centre_row - reach; row <= centre_row + reach && dropped < count; ++row) {
      for (int col = centre_col - reach; col <= centre_col + reach && dropped < count; ++col) {
        if (row < 0 || col < 0 || row >= map->rows || col >= map->cols) continue;
        const double dr = row - centre_row;
        const double dc = col - centre_col;
        const size_t index = map->Index(col, row);
        if (dr * dr + dc * dc > radius * radius || !map->valid[index]) continue;
        Invalidate(index, map);
        ++dropped;
      }
    }
  }
}

void CheckRange(double lo, double hi, double least, double most, const char* name) {
  PC_CHECK_INPUT(std::isfinite(lo) && std::isfinite(hi) && lo >= least && hi <= most && lo <= hi,
                 "{}: need {} <= min ({}) <= max ({}) <= {}",
                 name,
                 least,
                 lo,
                 hi,
                 most);
}

void CheckProbability(double p, const char* name) {
  PC_CHECK_INPUT(p >= 0.0 && p <= 1.0, "{} must lie in [0, 1], not {}", name, p);
}

bool Inside(const Box3d& box, const Vector3d& p, double grow) {
  return (p.array() >= box.min.array() - grow).all() && (p.array() <= box.max.array() + grow).all();
}

Vector3d Clamped(const Vector3d& p, const Box3d& box, double margin) {
  const Vector3d lo = box.min.array() + margin;
  const Vector3d hi = box.max.array() - margin;
  return p.cwiseMax(lo).cwiseMin(hi);
}

Texture RandomColour(CounterRng* rng) {
  return UniformTexture(Vector3f(static_cast<float>(Uniform(rng, 0.2, 0.9)),
                                 static_cast<float>(Uniform(rng, 0.2, 0.9)),
                                 static_cast<float>(Uniform(rng, 0.2, 0.9))));
}

// A uniformly random rotation: a 4-D standard normal quaternion, normalised.
Eigen::Quaterniond RandomRotation(NormalDraws* normal) {
  for (;;) {
    const Vector3d xyz = normal->Next3();
    const Eigen::Quaterniond q(normal->Next(), xyz.x(), xyz.y(), xyz.z());
    if (q.norm() > 1e-6) return q.normalized();
  }
}

// The hand-held path fit inside `room` (wall_margin from every face).
std::vector<Pose> FitTrajectory(const Box3d& room,
                                const PretrainingSceneOptions& options,
                                CounterRng* rng) {
  TrajectoryOptions path;
  path.frames = static_cast<size_t>(options.min_frames) +
                rng->NextBelow(static_cast<uint64_t>(options.max_frames - options.min_frames + 1));
  path.loops = Uniform(rng, 1.0, 3.0);
  path.seed = rng->NextBits();
  // The generator keeps |x| <= 0.95 extent + jitter and |y| <= 0.96 extent +
  // jitter about the origin; the path is then shifted within the slack left.
  const Vector3d half = 0.5 * (room.max - room.min);
  const double usable = std::min(half.x(), half.y()) - options.wall_margin - path.jitter;
  path.extent = Uniform(rng, 0.5, 1.0) * usable / 0.96;
  const double slack_x = half.x() - options.wall_margin - path.jitter - 0.95 * path.extent;
  const double slack_y = half.y() - options.wall_margin - path.jitter - 0.96 * path.extent;
  const double height = room.max.z() - room.min.z();
  const double free_height = 0.5 * (height - 2.0 * options.wall_margin) - path.jitter;
  path.height_range = std::min(path.height_range, 0.5 * free_height);
  const double lowest = options.wall_margin + path.jitter + path.height_range;
  const double highest = height - lowest;
  path.height = std::clamp(
      Uniform(rng, options.min_camera_height, options.max_camera_height), lowest, highest);
  const Vector3d shift(0.5 * (room.min.x() + room.max.x()) + Uniform(rng, -slack_x, slack_x),
                       0.5 * (room.min.y() + room.max.y()) + Uniform(rng, -slack_y, slack_y),
                       room.min.z());
  std::vector<Pose> poses = GenerateHandheldTrajectory(path);
  const Box3d inner{room.min.array() + options.wall_margin, room.max.array() - options.wall_margin};
  for (Pose& pose : poses) {
    pose.translation += shift;
    PC_ASSERT(Inside(inner, pose.translation, 1e-9),
              "hand-held path leaves the room's margins at ({}, {}, {})",
              pose.translation.x(),
              pose.translation.y(),
              pose.translation.z());
  }
  return poses;
}

// Boxes on the floor of `room` that keep object_clearance from every camera centre.
std::vector<Box3d> PlaceObjects(const Box3d& room,
                                const std::vector<Pose>& poses,
                                const PretrainingSceneOptions& options,
                                CounterRng* rng) {
  constexpr int kAttempts = 10;
  const int count = options.min_objects +
                    static_cast<int>(rng->NextBelow(options.max_objects - options.min_objects + 1));
  const Vector3d room_size = room.max - room.min;
  const Vector3d most(std::min(options.max_object_size, room_size.x()),
                      std::min(options.max_object_size, room_size.y()),
                      std::min(options.max_object_size, room_size.z() - options.wall_margin));
  std::vector<Box3d> objects;
  for (int i = 0; i < count; ++i) {
    for (int attempt = 0; attempt < kAttempts; ++attempt) {
      Vector3d size;
      for (int a = 0; a < 3; ++a) {
        size[a] = Uniform(rng, std::min(options.min_object_size, most[a]), most[a]);
      }
      const Vector3d corner(Uniform(rng, room.min.x(), room.max.x() - size.x()),
                            Uniform(rng, room.min.y(), room.max.y() - size.y()),
                            room.min.z());
      const Box3d box{corner, corner + size};
      const bool clear = std::none_of(poses.begin(), poses.end(), [&](const Pose& pose) {
        return Inside(box, pose.translation, options.object_clearance);
      });
      if (clear) {
        objects.push_back(box);
        break;
      }
    }
  }
  return objects;
}

Intrinsics RandomCamera(const PretrainingSceneOptions& options, CounterRng* rng) {
  const Eigen::Vector2i size = options.image_sizes[rng->NextBelow(options.image_sizes.size())];
  const double hfov = Uniform(rng, options.min_hfov_deg, options.max_hfov_deg) * kDegree;
  Intrinsics camera;
  camera.width = size.x();
  camera.height = size.y();
  camera.fx = 0.5 * size.x() / std::tan(0.5 * hfov);
  camera.fy = camera.fx;
  camera.cx = size.x() * (0.5 + Uniform(rng, -1.0, 1.0) * options.principal_point_jitter);
  camera.cy = size.y() * (0.5 + Uniform(rng, -1.0, 1.0) * options.principal_point_jitter);
  return camera;
}

// world_from_cam of a camera looking along `forward` (world z up, OpenCV
// axes: x right, y down), rolled about its axis by `roll` radians.
Eigen::Quaterniond Looking(const Vector3d& forward, double roll) {
  const Vector3d f = forward.normalized();
  Vector3d right = f.cross(Vector3d::UnitZ());
  right = right.norm() < 1e-9 ? Vector3d::UnitX() : right.normalized();
  const Vector3d down = f.cross(right);
  Eigen::Matrix3d world_from_cam;
  world_from_cam << right, down, f;
  return Eigen::Quaterniond(world_from_cam * Eigen::AngleAxisd(roll, Vector3d::UnitZ()))
      .normalized();
}

// An integer uniform in [lo, hi] (lo <= hi).
int UniformCount(CounterRng* rng, int lo, int hi) {
  return lo + static_cast<int>(rng->NextBelow(static_cast<uint64_t>(hi - lo + 1)));
}

int FrameCount(const PretrainingSceneOptions& options, CounterRng* rng) {
  return UniformCount(rng, options.min_frames, options.max_frames);
}

// A ground patch at z = 0 (its corner, x and y extents), then `boxes`
// standing on it, each its own random colour.
void AddGroundAndBoxes(const Vector3d& corner,
                       double size_x,
                       double size_y,
                       const std::vector<Box3d>& boxes,
                       CounterRng* rng,
                       SyntheticScene* scene) {
  AddPatch(corner, Vector3d::UnitX(), Vector3d::UnitY(), size_x, size_y, RandomColour(rng), scene);
  for (const Box3d& box : boxes) AddBox(box.min, box.max - box.min, RandomColour(rng), scene);
}

// A smooth random wobble in [-1, 1] along s in [0, 1]: two sines of random
// phase, a slow one and one of 2-5 periods.
struct Wobble {
  double phase_slow = 0, phase_fast = 0, periods = 3;
  explicit Wobble(CounterRng* rng)
      : phase_slow(2 * std::numbers::pi * rng->NextUniform()),
        phase_fast(2 * std::numbers::pi * rng->NextUniform()),
        periods(Uniform(rng, 2.0, 5.0)) {}
  double operator()(double s) const {
    return 0.6 * std::sin(2 * std::numbers::pi * s + phase_slow) +
           0.4 * std::sin(2 * std::numbers::pi * periods * s + phase_fast);
  }
};

// The object-centric kind: the layout, then cameras on a ring or spiral
// looking at the cluster.
std::vector<Pose> MakeObjectScene(const PretrainingSceneOptions& options,
                                  CounterRng* layout,
                                  CounterRng* path,
                                  SyntheticScene* scene,
                                  PretrainingScene* out) {
  const ObjectSceneOptions& o = options.object;
  const double cluster = Uniform(layout, o.min_cluster_radius, o.max_cluster_radius);
  const int count = UniformCount(layout, o.min_objects, o.max_objects);
  double top = 0.0;
  for (int i = 0; i < count; ++i) {
    const Vector3d size(Uniform(layout, o.min_object_size, o.max_object_size),
                        Uniform(layout, o.min_object_size, o.max_object_size),
                        Uniform(layout, o.min_object_size, o.max_object_size));
    const double angle = 2 * std::numbers::pi * layout->NextUniform();
    const double radius = cluster * std::sqrt(layout->NextUniform());
    const Vector3d corner(
        radius * std::cos(angle) - 0.5 * size.x(), radius * std::sin(angle) - 0.5 * size.y(), 0.0);
    out->objects.push_back(Box3d{corner, corner + size});
    top = std::max(top, size.z());
  }
  // The orbit keeps 0.5 m from the cluster's largest box, its 10% wobble included.
  const double least = (cluster + std::sqrt(0.5) * o.max_object_size + 0.5) / 0.9;
  const double orbit =
      Uniform(layout, std::max(o.min_orbit_radius, least), std::max(o.max_orbit_radius, least));
  const int backdrop = UniformCount(layout, o.min_backdrop, o.max_backdrop);
  for (int i = 0; i < backdrop; ++i) {
    const Vector3d size(
        Uniform(layout, 1.0, 4.0), Uniform(layout, 1.0, 4.0), Uniform(layout, 1.0, 4.0));
    const double angle = 2 * std::numbers::pi * layout->NextUniform();
    const double radius = orbit * Uniform(layout, 1.5, 3.0) + 0.5 * size.head<2>().norm();
    const Vector3d corner(
        radius * std::cos(angle) - 0.5 * size.x(), radius * std::sin(angle) - 0.5 * size.y(), 0.0);
    out->objects.push_back(Box3d{corner, corner + size});
  }
  const double ground = 4.0 * orbit + 4.0;
  AddGroundAndBoxes(
      Vector3d(-ground, -ground, 0.0), 2 * ground, 2 * ground, out->objects, layout, scene);

  // The path: a ring at one height or a spiral between two, its radius
  // wobbling by 10%, the aim wandering over the cluster.
  const double lowest = options.wall_margin + 0.05;
  const double h0 = std::max(lowest, Uniform(path, o.min_orbit_height, o.max_orbit_height));
  const double h1 = path->NextUniform() < o.spiral_probability
                        ? std::max(lowest, Uniform(path, o.min_orbit_height, o.max_orbit_height))
                        : h0;
  const double turns = Uniform(path, 0.6, 2.0);
  const double start = 2 * std::numbers::pi * path->NextUniform();
  const double direction = path->NextUniform() < 0.5 ? -1.0 : 1.0;
  const Wobble radius_wobble(path), aim_x(path), aim_y(path), aim_z(path), roll(path);
  const int frames = FrameCount(options, path);
  std::vector<Pose> poses(static_cast<size_t>(frames));
  for (int i = 0; i < frames; ++i) {
    const double s = static_cast<double>(i) / std::max(1, frames - 1);
    const double angle = start + direction * 2 * std::numbers::pi * turns * s;
    const double r = orbit * (1.0 + 0.1 * radius_wobble(s));
    Pose& pose = poses[static_cast<size_t>(i)];
    pose.translation = Vector3d(r * std::cos(angle), r * std::sin(angle), h0 + (h1 - h0) * s);
    const Vector3d aim(
        0.5 * cluster * aim_x(s), 0.5 * cluster * aim_y(s), 0.5 * top * (1.0 + 0.5 * aim_z(s)));
    pose.rotation = Looking(aim - pose.translation, 3.0 * kDegree * roll(s));
  }
  const double reach = 1.1 * orbit + 0.5;
  out->room = Box3d{Vector3d(-reach, -reach, 0.0),
                    Vector3d(reach, reach, std::max(h0, h1) + options.wall_margin + 1.0)};
  return poses;
}

// The street kind: buildings along one or both sides of a street along x,
// the camera moving forward along it.
std::vector<Pose> MakeStreetScene(const PretrainingSceneOptions& options,
                                  CounterRng* layout,
                                  CounterRng* path,
                                  SyntheticScene* scene,
                                  PretrainingScene* out) {
  const StreetSceneOptions& o = options.street;
  const double width = Uniform(layout, o.min_street_width, o.max_street_width);
  const double run = Uniform(layout, o.min_path_length, o.max_path_length);
  const double length = run + 120.0;  // buildings 60 m beyond either end of the run
  const bool single = layout->NextUniform() < o.single_side_probability;
  const double only_side = layout->NextUniform() < 0.5 ? -1.0 : 1.0;
  for (const double side : {-1.0, 1.0}) {
    if (single && side != only_side) continue;
    for (double x = -0.5 * length; x < 0.5 * length;) {
      const double along = Uniform(layout, 6.0, 20.0);
      const double depth = Uniform(layout, 8.0, 15.0);
      const double height = Uniform(layout, o.min_building_height, o.max_building_height);
      const double setback = Uniform(layout, 0.0, 3.0);
      const double near = side * (0.5 * width + setback);
      const double far = side * (0.5 * width + setback + depth);
      out->objects.push_back(Box3d{Vector3d(x, std::min(near, far), 0.0),
                                   Vector3d(x + along, std::max(near, far), height)});
      x += along + Uniform(layout, 0.0, 4.0);
    }
  }
  const double ground_y = 0.5 * width + 40.0;
  AddGroundAndBoxes(
      Vector3d(-0.5 * length, -ground_y, 0.0), length, 2 * ground_y, out->objects, layout, scene);

  // Forward along x (either way), swaying across the street, looking ahead
  // with a slow sweep of up to 30 degrees and a little pitch and roll.
  const double heading = path->NextUniform() < 0.5 ? 0.0 : std::numbers::pi;
  const double lane = Uniform(path, -0.25, 0.25) * width;
  const double sway = std::min(0.15 * width, 0.5 * width - std::abs(lane) - 2.0);
  const double height = Uniform(path, o.min_camera_height, o.max_camera_height);
  const Wobble y_wobble(path), z_wobble(path), yaw(path), pitch(path), roll(path);
  const int frames = FrameCount(options, path);
  std::vector<Pose> poses(static_cast<size_t>(frames));
  for (int i = 0; i < frames; ++i) {
    const double s = static_cast<double>(i) / std::max(1, frames - 1);
    const double x = (s - 0.5) * run * (heading == 0.0 ? 1.0 : -1.0);
    Pose& pose = poses[static_cast<size_t>(i)];
    pose.translation =
        Vector3d(x, lane + std::max(0.0, sway) * y_wobble(s), height + 0.1 * z_wobble(s));
    const double a = heading + 30.0 * kDegree * yaw(s);
    const double b = 8.0 * kDegree * pitch(s);
    pose.rotation =
        Looking(Vector3d(std::cos(a) * std::cos(b), std::sin(a) * std::cos(b), std::sin(b)),
                2.0 * kDegree * roll(s));
  }
  out->room = Box3d{Vector3d(-0.5 * run - 5.0, -0.5 * width, 0.0),
                    Vector3d(0.5 * run + 5.0, 0.5 * width, height + 3.0)};
  return poses;
}

// The scene, its training poses and their statistics moved into a random
// world frame (the kWorld draws).
PretrainingScene InWorldFrame(uint64_t seed,
                              const PretrainingSceneOptions& options,
                              const SyntheticScene& local,
                              const std::vector<Pose>& poses_in_room,
                              PretrainingScene out) {
  CounterRng world_rng(seed, kSceneStream, kWorld);
  NormalDraws normal(world_rng);
  out.world_from_room.rotation = RandomRotation(&normal);
  for (int a = 0; a < 3; ++a) {
    out.world_from_room.translation[a] = Uniform(&world_rng, -1.0, 1.0) * options.max_world_offset;
  }
  out.scene = Transformed(local, out.world_from_room);
  out.training_poses.reserve(poses_in_room.size());
  for (const Pose& pose : poses_in_room) out.training_poses.push_back(out.world_from_room * pose);
  for (const Pose& pose : out.training_poses) out.mean_t += pose.translation;
  out.mean_t /= static_cast<double>(out.training_poses.size());
  out.sigma_t = ComputeSigmaT(out.training_poses);
  return out;
}

}  // namespace

size_t CoordinateMap::CountValid() const {
  return static_cast<size_t>(std::count(valid.begin(), valid.end(), uint8_t{1}));
}

CoordinateMap ExactCoordinateMap(const SyntheticScene& scene,
                                 const Pose& world_from_cam,
                                 const Intrinsics& camera,
                                 int cell) {
  camera.Check("coordinate map camera");
  PC_CHECK_INPUT(cell >= 1, "coordinate map: cell must be >= 1 pixel, not {}", cell);
  CoordinateMap map;
  map.cols = camera.width / cell;
  map.rows = camera.height / cell;
  map.cell = cell;
  map.points.assign(static_cast<size_t>(map.cols) * map.rows, Vector3f::Zero());
  map.valid.assign(map.points.size(), 0);
  const Eigen::Matrix3d rotation = world_from_cam.RotationMatrix();
  for (int row = 0; row < map.rows; ++row) {
    for (int col = 0; col < map.cols; ++col) {
      const Eigen::Vector2d pixel = map.CellCentre(col, row);
      const Vector3d ray_in_cam(
          (pixel.x() - camera.cx) / camera.fx, (pixel.y() - camera.cy) / camera.fy, 1.0);
      const RayHit hit =
          CastRay(scene, world_from_cam.translation, rotation * ray_in_cam.normalized());
      if (!hit.hit()) continue;
      map.points[map.Index(col, row)] = hit.p_in_scene.cast<float>();
      map.valid[map.Index(col, row)] = 1;
    }
  }
  return map;
}

void MapCorruptionOptions::Check() const {
  PC_CHECK_INPUT(std::isfinite(noise_base) && noise_base >= 0 && std::isfinite(noise_per_metre) &&
                     noise_per_metre >= 0,
                 "map corruption: noise_base ({}) and noise_per_metre ({}) must be finite, >= 0",
                 noise_base,
                 noise_per_metre);
  CheckRange(min_noise_scale, max_noise_scale, 0.0, 1e6, "map corruption noise scale");
  CheckRange(
      min_missing_fraction, max_missing_fraction, 0.0, 1.0, "map corruption missing fraction");
  CheckRange(
      min_outlier_fraction, max_outlier_fraction, 0.0, 1.0, "map corruption outlier fraction");
  CheckProbability(blob_probability, "map corruption blob_probability");
  CheckProbability(outlier_from_map_probability, "map corruption outlier_from_map_probability");
  PC_CHECK_INPUT(std::isfinite(blob_radius_cells) && blob_radius_cells > 0,
                 "map corruption: blob_radius_cells must be > 0, not {}",
                 blob_radius_cells);
  PC_CHECK_INPUT(std::isfinite(outlier_margin) && outlier_margin >= 0,
                 "map corruption: outlier_margin must be >= 0, not {}",
                 outlier_margin);
}

void CorruptCoordinateMap(const MapCorruptionOptions& options,
                          const Pose& world_from_cam,
                          uint64_t seed,
                          CoordinateMap* map) {
  options.Check();
  const size_t cells = static_cast<size_t>(map->cols) * map->rows;
  PC_ASSERT(map->points.size() == cells && map->valid.size() == cells,
            "coordinate map of {} x {} cells holds {} points and {} flags",
            map->cols,
            map->rows,
            map->points.size(),
            map->valid.size());
  CounterRng fractions(seed, kCorruptionStream, kFractions);
  const double noise_scale = Uniform(&fractions, options.min_noise_scale, options.max_noise_scale);
  const double missing =
      Uniform(&fractions, options.min_missing_fraction, options.max_missing_fraction);
  const double outliers =
      Uniform(&fractions, options.min_outlier_fraction, options.max_outlier_fraction);
  const bool blobs = fractions.NextUniform() < options.blob_probability;

  std::vector<uint32_t> valid_cells;
  Vector3f lo = Vector3f::Constant(std::numeric_limits<float>::infinity());
  Vector3f hi = -lo;
  for (size_t i = 0; i < cells; ++i) {
    if (!map->valid[i]) continue;
    valid_cells.push_back(static_cast<uint32_t>(i));
    lo = lo.cwiseMin(map->points[i]);
    hi = hi.cwiseMax(map->points[i]);
  }
  if (valid_cells.empty()) return;
  const std::vector<Vector3f> exact = map->points;

  CounterRng drop(seed, kCorruptionStream, kDropped);
  const size_t dropped = CountOf(missing, valid_cells.size());
  if (blobs) {
    DropBlobs(dropped, options.blob_radius_cells, valid_cells, &drop, map);
  } else {
    std::vector<uint32_t> order = valid_cells;
    ChooseFront(dropped, &drop, &order);
    for (size_t k = 0; k < dropped; ++k) Invalidate(order[k], map);
  }

  std::vector<uint32_t> kept;
  for (const uint32_t i : valid_cells) {
    if (map->valid[i]) kept.push_back(i);
  }
  CounterRng outlier(seed, kCorruptionStream, kOutliers);
  const size_t outlier_count = CountOf(outliers, kept.size());
  ChooseFront(outlier_count, &outlier, &kept);
  const Vector3d box_lo = lo.cast<double>().array() - options.outlier_margin;
  const Vector3d box_size = (hi - lo).cast<double>().array() + 2.0 * options.outlier_margin;
  for (size_t k = 0; k < outlier_count; ++k) {
    const uint32_t i = kept[k];
    if (valid_cells.size() >= 2 && outlier.NextUniform() < options.outlier_from_map_probability) {
      uint32_t source = i;
      while (source == i) source = valid_cells[outlier.NextBelow(valid_cells.size())];
      map->points[i] = exact[source];
    } else {
      const Vector3d u(outlier.NextUniform(), outlier.NextUniform(), outlier.NextUniform());
      map->points[i] = (box_lo + box_size.cwiseProduct(u)).cast<float>();
    }
  }

  if (noise_scale == 0.0 || (options.noise_base == 0.0 && options.noise_per_metre == 0.0)) return;
  const Pose cam_from_world = world_from_cam.Inverse();
  const Eigen::Matrix3d rotation = cam_from_world.RotationMatrix();
  NormalDraws normal(CounterRng(seed, kCorruptionStream, kNoise));
  for (size_t k = outlier_count; k < kept.size(); ++k) {
    const uint32_t i = kept[k];
    const Vector3d p = exact[i].cast<double>();
    const double depth = std::max(0.0, rotation.row(2).dot(p) + cam_from_world.translation.z());
    const double sigma = noise_scale * (options.noise_base + options.noise_per_metre * depth);
    map->points[i] = (p + sigma * normal.Next3()).cast<float>();
  }
}

void PretrainingSceneOptions::Check() const {
  CheckRange(min_room_size, max_room_size, 1e-3, 1e6, "pretraining room size");
  CheckRange(min_room_height, max_room_height, 1e-3, 1e6, "pretraining room height");
  // The trajectory needs a few centimetres between the margins.
  PC_CHECK_INPUT(std::isfinite(wall_margin) && wall_margin >= 0 &&
                     2.0 * wall_margin + 0.1 <= std::min(min_room_size, min_room_height),
                 "pretraining scene: wall_margin ({}) must be >= 0 and leave 0.1 m inside the "
                 "smallest room ({} x {} m)",
                 wall_margin,
                 min_room_size,
                 min_room_height);
  PC_CHECK_INPUT(0 <= min_objects && min_objects <= max_objects && max_objects <= 1000,
                 "pretraining scene: need 0 <= min_objects ({}) <= max_objects ({}) <= 1000",
                 min_objects,
                 max_objects);
  CheckRange(min_object_size, max_object_size, 1e-3, 1e6, "pretraining object size");
  PC_CHECK_INPUT(std::isfinite(object_clearance) && object_clearance >= 0,
                 "pretraining scene: object_clearance must be >= 0, not {}",
                 object_clearance);
  PC_CHECK_INPUT(2 <= min_frames && min_frames <= max_frames && max_frames <= 1000000,
                 "pretraining scene: need 2 <= min_frames ({}) <= max_frames ({}) <= 1000000",
                 min_frames,
                 max_frames);
  CheckRange(min_camera_height, max_camera_height, 0.0, 1e6, "pretraining camera height");
  PC_CHECK_INPUT(std::isfinite(max_world_offset) && max_world_offset >= 0,
                 "pretraining scene: max_world_offset must be >= 0, not {}",
                 max_world_offset);
  CheckRange(min_hfov_deg, max_hfov_deg, 1.0, 170.0, "pretraining horizontal field of view (deg)");
  PC_CHECK_INPUT(!image_sizes.empty(), "pretraining scene: image_sizes is empty");
  for (const Eigen::Vector2i& size : image_sizes) {
    PC_CHECK_INPUT(size.x() > 0 && size.y() > 0,
                   "pretraining scene: image size {} x {} must be positive",
                   size.x(),
                   size.y());
  }
  PC_CHECK_INPUT(principal_point_jitter >= 0 && principal_point_jitter <= 0.5,
                 "pretraining scene: principal_point_jitter must lie in [0, 0.5], not {}",
                 principal_point_jitter);
  if (kind == SceneKind::kObject) object.Check();
  if (kind == SceneKind::kStreet) street.Check();
}

void ObjectSceneOptions::Check() const {
  CheckRange(min_cluster_radius, max_cluster_radius, 0.0, 1e4, "object scene cluster radius");
  PC_CHECK_INPUT(1 <= min_objects && min_objects <= max_objects && max_objects <= 1000,
                 "object scene: need 1 <= min_objects ({}) <= max_objects ({}) <= 1000",
                 min_objects,
                 max_objects);
  CheckRange(min_object_size, max_object_size, 1e-3, 1e4, "object scene object size");
  CheckRange(min_orbit_radius, max_orbit_radius, 1e-3, 1e4, "object scene orbit radius");
  CheckRange(min_orbit_height, max_orbit_height, 0.0, 1e4, "object scene orbit height");
  CheckProbability(spiral_probability, "object scene spiral_probability");
  PC_CHECK_INPUT(0 <= min_backdrop && min_backdrop <= max_backdrop && max_backdrop <= 1000,
                 "object scene: need 0 <= min_backdrop ({}) <= max_backdrop ({}) <= 1000",
                 min_backdrop,
                 max_backdrop);
}

void StreetSceneOptions::Check() const {
  // The camera sways within the street, 2 m or more from its edges.
  CheckRange(min_street_width, max_street_width, 5.0, 1e4, "street scene width");
  CheckRange(min_building_height, max_building_height, 0.1, 1e4, "street scene building height");
  CheckRange(min_path_length, max_path_length, 0.1, 1e5, "street scene path length");
  CheckRange(min_camera_height, max_camera_height, 0.1, 1e4, "street scene camera height");
  CheckProbability(single_side_probability, "street scene single_side_probability");
}

const char* SceneKindName(SceneKind kind) {
  switch (kind) {
    case SceneKind::kRoom:
      return "room";
    case SceneKind::kObject:
      return "object";
    case SceneKind::kStreet:
      return "street";
  }
  return "?";
}

SceneKind ParseSceneKind(const std::string& name) {
  for (const SceneKind kind : {SceneKind::kRoom, SceneKind::kObject, SceneKind::kStreet}) {
    if (name == SceneKindName(kind)) return kind;
  }
  ThrowInputError("unknown scene kind '{}' (room, object or street)", name);
}

PretrainingScene MakePretrainingScene(uint64_t seed, const PretrainingSceneOptions& options) {
  options.Check();
  PretrainingScene out;
  out.kind = options.kind;
  if (options.kind != SceneKind::kRoom) {
    CounterRng layout(seed, kSceneStream, kLayout);
    CounterRng path(seed, kSceneStream, kPath);
    SyntheticScene local;
    const std::vector<Pose> poses = options.kind == SceneKind::kObject
                                        ? MakeObjectScene(options, &layout, &path, &local, &out)
                                        : MakeStreetScene(options, &layout, &path, &local, &out);
    out.camera = RandomCamera(options, &path);
    return InWorldFrame(seed, options, local, poses, std::move(out));
  }
  CounterRng room_rng(seed, kSceneStream, kRoom);
  const double size_x = Uniform(&room_rng, options.min_room_size, options.max_room_size);
  const double size_y = Uniform(&room_rng, options.min_room_size, options.max_room_size);
  const double size_z = Uniform(&room_rng, options.min_room_height, options.max_room_height);
  out.room = Box3d{Vector3d(-0.5 * size_x, -0.5 * size_y, 0.0),
                   Vector3d(0.5 * size_x, 0.5 * size_y, size_z)};
  SyntheticScene room_scene;
  std::array<Texture, 6> faces;
  for (Texture& face : faces) face = RandomColour(&room_rng);
  AddRoomShell(out.room, faces, &room_scene);
  const std::vector<Pose> poses_in_room = FitTrajectory(out.room, options, &room_rng);
  out.camera = RandomCamera(options, &room_rng);

  CounterRng object_rng(seed, kSceneStream, kObjects);
  out.objects = PlaceObjects(out.room, poses_in_room, options, &object_rng);
  for (const Box3d& box : out.objects) {
    AddBox(box.min, box.max - box.min, RandomColour(&object_rng), &room_scene);
  }

  return InWorldFrame(seed, options, room_scene, poses_in_room, std::move(out));
}

void HeadSampleOptions::Check() const {
  PC_CHECK_INPUT(cell >= 1, "head sample: cell must be >= 1 pixel, not {}", cell);
  PC_CHECK_INPUT(std::isfinite(offset_sigma) && offset_sigma >= 0 &&
                     std::isfinite(angle_sigma_deg) && angle_sigma_deg >= 0,
                 "head sample: offset_sigma ({}) and angle_sigma_deg ({}) must be finite, >= 0",
                 offset_sigma,
                 angle_sigma_deg);
  PC_CHECK_INPUT(std::isfinite(wall_margin) && wall_margin >= 0,
                 "head sample: wall_margin must be >= 0, not {}",
                 wall_margin);
  corruption.Check();
}

HeadSample MakeHeadSample(const PretrainingScene& scene,
                          uint64_t seed,
                          const HeadSampleOptions& options) {
  constexpr int kAttempts = 8;
  options.Check();
  PC_CHECK_INPUT(!scene.training_poses.empty(), "head sample: the scene has no training poses");
  CounterRng rng(seed, kSampleStream, 0);
  const Pose& training = scene.training_poses[rng.NextBelow(scene.training_poses.size())];
  const Pose room_from_world = scene.world_from_room.Inverse();
  const Vector3d start = room_from_world * training.translation;
  // The offset is isotropic, so it is drawn in the room frame, where the
  // clamp and the objects are. Without a free draw the training centre is kept.
  NormalDraws normal(CounterRng(seed, kSampleStream, 1));
  Vector3d centre = start;
  for (int attempt = 0; attempt < kAttempts; ++attempt) {
    const Vector3d offset = options.offset_sigma * scene.sigma_t * normal.Next3();
    const Vector3d candidate = Clamped(start + offset, scene.room, options.wall_margin);
    const bool clear =
        std::none_of(scene.objects.begin(), scene.objects.end(), [&](const Box3d& box) {
          return Inside(box, candidate, options.wall_margin);
        });
    if (clear) {
      centre = candidate;
      break;
    }
  }
  const Vector3d angles = options.angle_sigma_deg * kDegree * normal.Next3();
  HeadSample sample;
  sample.world_from_cam = PerturbPose(training,
                                      scene.world_from_room * centre - training.translation,
                                      angles.x(),
                                      angles.y(),
                                      angles.z());
  sample.map = ExactCoordinateMap(scene.scene, sample.world_from_cam, scene.camera, options.cell);
  CorruptCoordinateMap(options.corruption, sample.world_from_cam, rng.NextBits(), &sample.map);
  return sample;
}

}  // namespace posecompass
