#include "posecompass/regressor/map_relative/map_store.h"

#include <cstdint>
#include <cstring>
#include <string_view>
#include <unordered_map>
#include <unordered_set>

#include "posecompass/util/error.h"
#include "posecompass/util/files.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;

constexpr std::string_view kMagic = "PCMAPS\r\n";
constexpr std::uint32_t kVersion = 1;
// Bounds that keep a corrupt count from asking for absurd memory.
constexpr int kMaxSide = 4096;
constexpr std::uint32_t kMaxName = 1 << 16;

std::uint64_t Fnv1a(const char* data, size_t size) {
  std::uint64_t hash = 14695981039346656037ull;
  for (size_t i = 0; i < size; ++i) {
    hash ^= static_cast<unsigned char>(data[i]);
    hash *= 1099511628211ull;
  }
  return hash;
}

template <typename T>
void Put(std::string* out, const T& value) {
  out->append(reinterpret_cast<const char*>(&value), sizeof(T));
}

void PutPart(std::string* out, const StoredMaps& part, const char* what) {
  PC_CHECK_INPUT(part.maps.size() == part.size() && part.starts.size() == part.size(),
                 "the {} frames' store has {} names, {} maps and {} start poses",
                 what,
                 part.size(),
                 part.maps.size(),
                 part.starts.size());
  std::unordered_set<std::string> seen;
  for (const std::string& name : part.names) {
    PC_CHECK_INPUT(!name.empty() && seen.insert(name).second,
                   "the {} frames' store names a frame '{}' twice or not at all",
                   what,
                   name);
  }
  Put(out, static_cast<std::uint64_t>(part.size()));
  for (size_t i = 0; i < part.size(); ++i) {
    const std::string& name = part.names[i];
    const CoordinateMap& map = part.maps[i];
    const PnpResult& start = part.starts[i];
    PC_ASSERT(map.points.size() == static_cast<size_t>(map.cols) * map.rows &&
                  map.valid.size() == map.points.size(),
              "map {} is not {}x{} cells",
              i,
              map.cols,
              map.rows);
    Put(out, static_cast<std::uint32_t>(name.size()));
    out->append(name);
    Put(out, static_cast<std::int32_t>(map.cols));
    Put(out, static_cast<std::int32_t>(map.rows));
    Put(out, static_cast<std::int32_t>(map.cell));
    out->append(reinterpret_cast<const char*>(map.points.data()->data()),
                map.points.size() * 3 * sizeof(float));
    out->append(reinterpret_cast<const char*>(map.valid.data()), map.valid.size());
    Put(out, static_cast<std::uint8_t>(start.found ? 1 : 0));
    const Pose& pose = start.world_from_cam;
    for (const double value : {pose.translation.x(),
                               pose.translation.y(),
                               pose.translation.z(),
                               pose.rotation.w(),
                               pose.rotation.x(),
                               pose.rotation.y(),
                               pose.rotation.z()}) {
      Put(out, value);
    }
    Put(out, static_cast<std::int32_t>(start.inliers));
    Put(out, static_cast<std::int32_t>(start.correspondences));
  }
}

// Reads the bytes of a file in order; every read checks what is left.
class Reader {
 public:
  Reader(const std::string& bytes, size_t end, const fs::path& path)
      : bytes_(bytes), end_(end), path_(path) {}

  template <typename T>
  T Get(const char* what) {
    T value;
    std::memcpy(&value, Take(sizeof(T), what), sizeof(T));
    return value;
  }
  const char* Take(size_t size, const char* what) {
    PC_CHECK_INPUT(size <= end_ - at_,
                   "{}: truncated map store (the file ends within {})",
                   path_.string(),
                   what);
    const char* data = bytes_.data() + at_;
    at_ += size;
    return data;
  }
  bool done() const { return at_ == end_; }

 private:
  const std::string& bytes_;
  size_t end_;
  size_t at_ = 0;
  const fs::path& path_;
};

StoredMaps GetPart(Reader* in, const fs::path& path) {
  StoredMaps part;
  const std::uint64_t count = in->Get<std::uint64_t>("a frame count");
  std::unordered_set<std::string> seen;
  for (std::uint64_t i = 0; i < count; ++i) {
    const std::uint32_t length = in->Get<std::uint32_t>("a name length");
    PC_CHECK_INPUT(length > 0 && length <= kMaxName,
                   "{}: corrupt map store (frame {} has a name of {} bytes)",
                   path.string(),
                   i,
                   length);
    std::string name(in->Take(length, "a frame name"), length);
    PC_CHECK_INPUT(
        seen.insert(name).second, "{}: corrupt map store (frame '{}' twice)", path.string(), name);
    CoordinateMap map;
    map.cols = in->Get<std::int32_t>("a map's grid");
    map.rows = in->Get<std::int32_t>("a map's grid");
    map.cell = in->Get<std::int32_t>("a map's grid");
    PC_CHECK_INPUT(map.cols > 0 && map.rows > 0 && map.cell > 0 && map.cols <= kMaxSide &&
                       map.rows <= kMaxSide && map.cell <= kMaxSide,
                   "{}: corrupt map store (frame '{}' has a {}x{} grid of {} px cells)",
                   path.string(),
                   name,
                   map.cols,
                   map.rows,
                   map.cell);
    const size_t cells = static_cast<size_t>(map.cols) * map.rows;
    map.points.resize(cells);
    std::memcpy(map.points.data()->data(),
                in->Take(cells * 3 * sizeof(float), "a map's points"),
                cells * 3 * sizeof(float));
    const char* valid = in->Take(cells, "a map's validity");
    map.valid.assign(valid, valid + cells);
    PnpResult start;
    start.found = in->Get<std::uint8_t>("a start pose") != 0;
    double values[7];
    for (double& value : values) value = in->Get<double>("a start pose");
    start.world_from_cam.translation = Eigen::Vector3d(values[0], values[1], values[2]);
    start.world_from_cam.rotation = Eigen::Quaterniond(values[3], values[4], values[5], values[6]);
    start.inliers = in->Get<std::int32_t>("a start pose");
    start.correspondences = in->Get<std::int32_t>("a start pose");
    part.names.push_back(std::move(name));
    part.maps.push_back(std::move(map));
    part.starts.push_back(start);
  }
  return part;
}

}  // namespace

StoredMaps StoredMaps::Select(const std::vector<std::string>& wanted,
                              const std::string& where) const {
  std::unordered_map<std::string, size_t> row_of;
  for (size_t i = 0; i < size(); ++i) row_of.emplace(names[i], i);
  StoredMaps selected;
  for (const std::string& name : wanted) {
    const auto found = row_of.find(name);
    PC_CHECK_INPUT(found != row_of.end(),
                   "{}: no stored map of frame '{}' (a store of another dataset?)",
                   where,
                   name);
    selected.names.push_back(name);
    selected.maps.push_back(maps[found->second]);
    selected.starts.push_back(starts[found->second]);
  }
  return selected;
}

void WriteMapStore(const fs::path& path, const MapStore& store) {
  std::string bytes(kMagic);
  Put(&bytes, kVersion);
  PutPart(&bytes, store.train, "training");
  PutPart(&bytes, store.test, "test");
  Put(&bytes, Fnv1a(bytes.data(), bytes.size()));
  WriteFileAtomic(path, bytes);
}

MapStore ReadMapStore(const fs::path& path) {
  const std::string bytes = ReadTextFile(path);
  constexpr size_t kHash = sizeof(std::uint64_t);
  PC_CHECK_INPUT(bytes.size() >= kMagic.size() + sizeof(kVersion) + kHash &&
                     std::string_view(bytes).substr(0, kMagic.size()) == kMagic,
                 "{}: not a PoseCompass map store",
                 path.string());
  const size_t end = bytes.size() - kHash;
  std::uint64_t hash;
  std::memcpy(&hash, bytes.data() + end, kHash);
  PC_CHECK_INPUT(hash == Fnv1a(bytes.data(), end),
                 "{}: corrupt or truncated map store (its checksum does not match)",
                 path.string());
  Reader in(bytes, end, path);
  in.Take(kMagic.size(), "the header");
  const std::uint32_t version = in.Get<std::uint32_t>("the header");
  PC_CHECK_INPUT(version == kVersion,
                 "{}: a map store of version {}, not {} (run the baseline stage again)",
                 path.string(),
                 version,
                 kVersion);
  MapStore store;
  store.train = GetPart(&in, path);
  store.test = GetPart(&in, path);
  PC_CHECK_INPUT(in.done(), "{}: corrupt map store (bytes after the test frames)", path.string());
  return store;
}

}  // namespace posecompass
