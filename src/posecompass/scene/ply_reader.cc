// PLY reader: the header (ply_header.cc) names the properties; this file maps
// the Gaussian ones by name and sizes the scene, and ply_binary_rows.cc or
// ply_ascii_rows.cc walk the data.
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <optional>
#include <string>
#include <utility>

#include "posecompass/scene/ply_header.h"
#include "posecompass/scene/ply_rows.h"
#include "posecompass/scene/scene_checks.h"
#include "posecompass/scene/scene_io.h"
#include "posecompass/util/error.h"

namespace posecompass {
namespace {

using scene_internal::PlyElement;
using scene_internal::PlyEncoding;
using scene_internal::PlyField;
using scene_internal::PlyHeader;
using scene_internal::PlyProperty;
using scene_internal::PlyType;
using scene_internal::PlyTypeName;
using scene_internal::PlyTypeSize;

constexpr size_t kNone = scene_internal::kNoField;

// Indices (into the vertex element's properties) of the Gaussian properties.
struct VertexProperties {
  std::array<size_t, 3> position{kNone, kNone, kNone};
  std::array<size_t, 3> dc{kNone, kNone, kNone};
  size_t opacity = kNone;
  std::array<size_t, 3> scale{kNone, kNone, kNone};
  std::array<size_t, 4> rotation{kNone, kNone, kNone, kNone};
  std::vector<size_t> rest;  // f_rest_0.. in order
  int sh_degree = 0;
};

// f_rest_<n> with n written canonically; nullopt for other names.
std::optional<size_t> RestIndex(std::string_view name) {
  constexpr std::string_view kPrefix = "f_rest_";
  if (!name.starts_with(kPrefix)) return std::nullopt;
  const std::string_view digits = name.substr(kPrefix.size());
  if (digits.empty() || digits.size() > 6 || (digits.size() > 1 && digits[0] == '0')) {
    return std::nullopt;
  }
  size_t index = 0;
  const auto result = std::from_chars(digits.data(), digits.data() + digits.size(), index);
  if (result.ec != std::errc() || result.ptr != digits.data() + digits.size()) return std::nullopt;
  return index;
}

size_t* RequiredSlot(VertexProperties* p, std::string_view name) {
  static constexpr std::array<std::string_view, 3> kPosition = {"x", "y", "z"};
  static constexpr std::array<std::string_view, 3> kDc = {"f_dc_0", "f_dc_1", "f_dc_2"};
  static constexpr std::array<std::string_view, 3> kScale = {"scale_0", "scale_1", "scale_2"};
  static constexpr std::array<std::string_view, 4> kRotation = {"rot_0", "rot_1", "rot_2", "rot_3"};
  for (int a = 0; a < 3; ++a) {
    if (name == kPosition[a]) return &p->position[a];
    if (name == kDc[a]) return &p->dc[a];
    if (name == kScale[a]) return &p->scale[a];
  }
  for (int a = 0; a < 4; ++a) {
    if (name == kRotation[a]) return &p->rotation[a];
  }
  if (name == "opacity") return &p->opacity;
  return nullptr;
}

void CheckFloatType(const PlyProperty& property, std::string_view name) {
  PC_CHECK_INPUT(!property.is_list,
                 "{}:{}: property '{}' is a list; expected a float or double",
                 name,
                 property.line,
                 property.name);
  PC_CHECK_INPUT(property.type == PlyType::kFloat32 || property.type == PlyType::kFloat64,
                 "{}:{}: property '{}' has type {}; expected float or double",
                 name,
                 property.line,
                 property.name,
                 PlyTypeName(property.type));
}

VertexProperties MapVertexProperties(const PlyElement& vertex, std::string_view name) {
  VertexProperties p;
  std::vector<size_t> rest_by_index;
  size_t rest_count = 0;
  size_t first_rest_line = 0;
  bool has_packed = false;
  for (size_t j = 0; j < vertex.properties.size(); ++j) {
    const PlyProperty& property = vertex.properties[j];
    if (property.name == "packed_position") has_packed = true;
    if (size_t* slot = RequiredSlot(&p, property.name)) {
      CheckFloatType(property, name);
      *slot = j;
    } else if (const std::optional<size_t> index = RestIndex(property.name)) {
      CheckFloatType(property, name);
      if (*index >= rest_by_index.size()) rest_by_index.resize(*index + 1, kNone);
      rest_by_index[*index] = j;
      if (rest_count++ == 0) first_rest_line = property.line;
    }
  }
  const auto require = [&](size_t slot, std::string_view property) {
    PC_CHECK_INPUT(slot != kNone,
                   "{}:{}: the vertex element has no property '{}' (a 3DGS PLY needs x y z "
                   "f_dc_0..2 opacity scale_0..2 rot_0..3){}",
                   name,
                   vertex.line,
                   property,
                   has_packed ? "; this looks like a compressed PLY: decompress it first, e.g. "
                                "with splat-transform"
                              : "");
  };
  const char* const kNames[] = {"x",
                                "y",
                                "z",
                                "f_dc_0",
                                "f_dc_1",
                                "f_dc_2",
                                "opacity",
                                "scale_0",
                                "scale_1",
                                "scale_2",
                                "rot_0",
                                "rot_1",
                                "rot_2",
                                "rot_3"};
  const size_t slots[] = {p.position[0],
                          p.position[1],
                          p.position[2],
                          p.dc[0],
                          p.dc[1],
                          p.dc[2],
                          p.opacity,
                          p.scale[0],
                          p.scale[1],
                          p.scale[2],
                          p.rotation[0],
                          p.rotation[1],
                          p.rotation[2],
                          p.rotation[3]};
  for (size_t s = 0; s < std::size(slots); ++s) require(slots[s], kNames[s]);

  switch (rest_count) {
    case 0:
      p.sh_degree = 0;
      break;
    case 9:
      p.sh_degree = 1;
      break;
    case 24:
      p.sh_degree = 2;
      break;
    case 45:
      p.sh_degree = 3;
      break;
    default:
      ThrowInputError("{}:{}: {} f_rest properties; expected 0, 9, 24 or 45 (SH degree 0..3)",
                      name,
                      first_rest_line,
                      rest_count);
  }
  for (size_t index = 0; index < rest_count; ++index) {
    PC_CHECK_INPUT(index < rest_by_index.size() && rest_by_index[index] != kNone,
                   "{}:{}: property f_rest_{} is missing ({} f_rest properties should be "
                   "f_rest_0..f_rest_{})",
                   name,
                   first_rest_line,
                   index,
                   rest_count,
                   rest_count - 1);
  }
  rest_by_index.resize(rest_count);
  p.rest = std::move(rest_by_index);
  return p;
}

// The destinations of every Gaussian value, for a scene already sized.
std::vector<PlyField> BuildFields(const VertexProperties& p,
                                  const PlyElement& vertex,
                                  GaussianScene* scene) {
  std::vector<PlyField> fields;
  const auto add = [&](size_t property, std::vector<float>& array, size_t first, size_t stride) {
    fields.push_back({property, vertex.properties[property].type, array.data(), first, stride});
  };
  for (size_t a = 0; a < 3; ++a) add(p.position[a], scene->positions, a, 3);
  for (size_t a = 0; a < 3; ++a) add(p.scale[a], scene->log_scales, a, 3);
  for (size_t a = 0; a < 4; ++a) add(p.rotation[a], scene->rotations, a, 4);
  add(p.opacity, scene->opacity_logits, 0, 1);
  const size_t k_count = static_cast<size_t>(scene->sh_coefficients());
  for (size_t c = 0; c < 3; ++c) add(p.dc[c], scene->sh, c * k_count, 3 * k_count);
  const size_t rest_per_channel = k_count - 1;
  for (size_t j = 0; j < p.rest.size(); ++j) {
    const size_t c = j / rest_per_channel;
    const size_t k = j % rest_per_channel + 1;
    add(p.rest[j], scene->sh, c * k_count + k, 3 * k_count);
  }
  return fields;
}

// The number of vertices a file of this size can hold at most, so that no
// allocation exceeds what the file could fill.
size_t MaxVerticesFor(const PlyHeader& header, const PlyElement& vertex, size_t data_bytes) {
  if (header.encoding == PlyEncoding::kAscii) {
    // Each value takes at least one character and one separator.
    return data_bytes / (2 * vertex.properties.size());
  }
  return data_bytes / vertex.min_row_bytes();
}

}  // namespace

GaussianScene ReadPlyFromMemory(std::string_view bytes,
                                std::string_view name,
                                const SceneReadOptions& options,
                                SceneReadSummary* summary) {
  if (summary != nullptr) *summary = SceneReadSummary{};
  const PlyHeader header = scene_internal::ParsePlyHeader(bytes, name);
  const auto vertex_it = std::find_if(header.elements.begin(),
                                      header.elements.end(),
                                      [](const PlyElement& e) { return e.name == "vertex"; });
  PC_CHECK_INPUT(
      vertex_it != header.elements.end(), "{}: the PLY header has no 'element vertex'", name);
  const PlyElement& vertex = *vertex_it;
  const VertexProperties properties = MapVertexProperties(vertex, name);

  GaussianScene scene;
  scene.sh_degree = properties.sh_degree;
  // Allocate no more than the file can fill; a count beyond that is caught
  // (with the vertex where the data ran out) while reading.
  const size_t capacity = static_cast<size_t>(std::min<uint64_t>(
      vertex.count, MaxVerticesFor(header, vertex, bytes.size() - header.data_offset)));
  scene.Resize(capacity);
  scene_internal::PlyVertexTarget target;
  target.vertex = &vertex;
  target.fields = BuildFields(properties, vertex, &scene);
  target.capacity = capacity;

  if (header.encoding == PlyEncoding::kAscii) {
    scene_internal::ReadAsciiPlyData(bytes, header, target, name);
  } else {
    const size_t trailing = scene_internal::ReadBinaryPlyData(bytes, header, target, name);
    PC_CHECK_INPUT(trailing < vertex.min_row_bytes(),
                   "{}: {} bytes follow the last element, room for more vertices than the "
                   "header's {} (the counts are wrong?)",
                   name,
                   trailing,
                   vertex.count);
    if (trailing > 0) {
      scene_internal::AddWarning(
          summary,
          fmt::format("{}: {} stray bytes after the last element ignored", name, trailing));
    }
  }
  if (scene.size() == 0) scene_internal::AddWarning(summary, fmt::format("{}: no vertices", name));
  if (summary != nullptr) summary->format = SceneFormat::kPly;
  scene_internal::CheckValues(&scene, name, "vertex", options, summary);
  return scene;
}

}  // namespace posecompass
