// PLY reader: the header (ply_header.cc) names the properties; this file maps
// the Gaussian ones by name and walks the data, binary or ASCII, checking every
// size before it reads.
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cstring>
#include <limits>
#include <optional>
#include <string>

#include "posecompass/scene/ply_header.h"
#include "posecompass/scene/scene_checks.h"
#include "posecompass/scene/scene_io.h"
#include "posecompass/util/error.h"

namespace posecompass {
namespace {

using scene_internal::PlyElement;
using scene_internal::PlyEncoding;
using scene_internal::PlyHeader;
using scene_internal::PlyProperty;
using scene_internal::PlyType;
using scene_internal::PlyTypeName;
using scene_internal::PlyTypeSize;

constexpr size_t kNone = std::numeric_limits<size_t>::max();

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

// One Gaussian value of a vertex and where it goes.
struct Field {
  size_t property;  // index into the vertex element's properties
  PlyType type;     // kFloat32 or kFloat64
  float* dst;       // destination of vertex 0
  size_t stride;    // floats between vertices in the destination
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
  const char* const kNames[] = {"x", "y", "z", "f_dc_0", "f_dc_1", "f_dc_2", "opacity",
                                "scale_0", "scale_1", "scale_2", "rot_0", "rot_1", "rot_2", "rot_3"};
  const size_t slots[] = {p.position[0], p.position[1], p.position[2], p.dc[0], p.dc[1],
                          p.dc[2], p.opacity, p.scale[0], p.scale[1], p.scale[2],
                          p.rotation[0], p.rotation[1], p.rotation[2], p.rotation[3]};
  for (size_t s = 0; s < std::size(slots); ++s) require(slots[s], kNames[s]);

  switch (rest_count) {
    case 0: p.sh_degree = 0; break;
    case 9: p.sh_degree = 1; break;
    case 24: p.sh_degree = 2; break;
    case 45: p.sh_degree = 3; break;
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
  p.rest.assign(rest_by_index.begin(), rest_by_index.begin() + rest_count);
  return p;
}

// The destinations of every Gaussian value, for a scene already sized.
std::vector<Field> BuildFields(const VertexProperties& p,
                               const PlyElement& vertex,
                               GaussianScene* scene) {
  std::vector<Field> fields;
  const auto add = [&](size_t property, float* dst, size_t stride) {
    fields.push_back({property, vertex.properties[property].type, dst, stride});
  };
  for (int a = 0; a < 3; ++a) add(p.position[a], scene->positions.data() + a, 3);
  for (int a = 0; a < 3; ++a) add(p.scale[a], scene->log_scales.data() + a, 3);
  for (int a = 0; a < 4; ++a) add(p.rotation[a], scene->rotations.data() + a, 4);
  add(p.opacity, scene->opacity_logits.data(), 1);
  const size_t k_count = static_cast<size_t>(scene->sh_coefficients());
  for (int c = 0; c < 3; ++c) add(p.dc[c], scene->sh.data() + c * k_count, 3 * k_count);
  const size_t rest_per_channel = k_count - 1;
  for (size_t j = 0; j < p.rest.size(); ++j) {
    const size_t c = j / rest_per_channel;
    const size_t k = j % rest_per_channel + 1;
    add(p.rest[j], scene->sh.data() + c * k_count + k, 3 * k_count);
  }
  return fields;
}

// A finite double beyond float's range becomes +/-inf (and is then rejected
// by the value checks), without relying on an out-of-range conversion.
float NarrowToFloat(double value) {
  constexpr double kMax = std::numeric_limits<float>::max();
  if (value > kMax) return std::numeric_limits<float>::infinity();
  if (value < -kMax) return -std::numeric_limits<float>::infinity();
  return static_cast<float>(value);
}

// ---------------------------------------------------------------- binary

template <typename T>
T LoadScalar(const char* p, bool swap) {
  std::array<char, sizeof(T)> raw;
  std::memcpy(raw.data(), p, sizeof(T));
  if (swap) std::reverse(raw.begin(), raw.end());
  T value;
  std::memcpy(&value, raw.data(), sizeof(T));
  return value;
}

float LoadFloat(const char* p, PlyType type, bool swap) {
  if (type == PlyType::kFloat32) return LoadScalar<float>(p, swap);
  return NarrowToFloat(LoadScalar<double>(p, swap));
}

long long LoadInteger(const char* p, PlyType type, bool swap) {
  switch (type) {
    case PlyType::kInt8: return LoadScalar<int8_t>(p, swap);
    case PlyType::kUint8: return LoadScalar<uint8_t>(p, swap);
    case PlyType::kInt16: return LoadScalar<int16_t>(p, swap);
    case PlyType::kUint16: return LoadScalar<uint16_t>(p, swap);
    case PlyType::kInt32: return LoadScalar<int32_t>(p, swap);
    case PlyType::kUint32: return LoadScalar<uint32_t>(p, swap);
    default: return -1;  // the header parser admits only integer count types
  }
}

class BinaryReader {
 public:
  BinaryReader(std::string_view bytes, const PlyHeader& header, std::string_view name)
      : bytes_(bytes),
        pos_(header.data_offset),
        swap_(header.encoding == PlyEncoding::kBinaryBigEndian),
        name_(name) {}

  // Reads (or, with fields empty, skips) every row of `element`; the fields
  // have room for `capacity` rows. `noun` names a row in messages ("vertex",
  // "element 'face' row").
  void ReadElement(const PlyElement& element,
                   std::string_view noun,
                   const std::vector<Field>& fields,
                   size_t capacity) {
    if (element.properties.empty() || element.count == 0) return;
    if (element.has_lists()) {
      ReadRowsWithLists(element, noun, fields, capacity);
    } else {
      ReadFixedRows(element, noun, fields, capacity);
    }
  }

  size_t remaining() const { return bytes_.size() - pos_; }

 private:
  void ThrowEndsEarly(const PlyElement& element, std::string_view noun, uint64_t row) const {
    ThrowInputError("{}: the file ends early: {} {} of {} is cut off (the file has {} bytes)",
                    name_,
                    noun,
                    row,
                    element.count,
                    bytes_.size());
  }

  void ReadFixedRows(const PlyElement& element,
                     std::string_view noun,
                     const std::vector<Field>& fields,
                     size_t capacity) {
    const size_t stride = element.min_row_bytes();
    const size_t available = remaining();
    if (element.count > available / stride) ThrowEndsEarly(element, noun, available / stride);
    if (!fields.empty() && element.count > capacity) ThrowEndsEarly(element, noun, capacity);
    std::vector<size_t> offsets;
    size_t offset = 0;
    for (const PlyProperty& property : element.properties) {
      offsets.push_back(offset);
      offset += static_cast<size_t>(PlyTypeSize(property.type));
    }
    const size_t rows = static_cast<size_t>(element.count);
    const char* data = bytes_.data() + pos_;
    for (const Field& field : fields) {
      const char* src = data + offsets[field.property];
      float* dst = field.dst;
      if (field.type == PlyType::kFloat32 && !swap_) {
        for (size_t r = 0; r < rows; ++r, src += stride, dst += field.stride) {
          std::memcpy(dst, src, sizeof(float));
        }
      } else {
        for (size_t r = 0; r < rows; ++r, src += stride, dst += field.stride) {
          *dst = LoadFloat(src, field.type, swap_);
        }
      }
    }
    pos_ += rows * stride;
  }

  void ReadRowsWithLists(const PlyElement& element,
                         std::string_view noun,
                         const std::vector<Field>& fields,
                         size_t capacity) {
    std::vector<size_t> offsets(element.properties.size());
    for (uint64_t row = 0; row < element.count; ++row) {
      // Every row takes at least min_row_bytes, so a row beyond the capacity
      // (sized from the file) cannot be complete.
      if (!fields.empty() && row >= capacity) ThrowEndsEarly(element, noun, row);
      const std::string_view rest = bytes_.substr(pos_);
      size_t at = 0;
      for (size_t j = 0; j < element.properties.size(); ++j) {
        const PlyProperty& property = element.properties[j];
        offsets[j] = at;
        if (!property.is_list) {
          const size_t size = static_cast<size_t>(PlyTypeSize(property.type));
          if (size > rest.size() - at) ThrowEndsEarly(element, noun, row);
          at += size;
          continue;
        }
        const size_t count_size = static_cast<size_t>(PlyTypeSize(property.count_type));
        if (count_size > rest.size() - at) ThrowEndsEarly(element, noun, row);
        const long long items = LoadInteger(rest.data() + at, property.count_type, swap_);
        PC_CHECK_INPUT(items >= 0,
                       "{}: {} {}: list '{}' has a negative length {}",
                       name_,
                       noun,
                       row,
                       property.name,
                       items);
        at += count_size;
        const size_t item_size = static_cast<size_t>(PlyTypeSize(property.type));
        if (static_cast<unsigned long long>(items) > (rest.size() - at) / item_size) {
          ThrowEndsEarly(element, noun, row);
        }
        at += static_cast<size_t>(items) * item_size;
      }
      for (const Field& field : fields) {
        field.dst[row * field.stride] = LoadFloat(rest.data() + offsets[field.property],
                                                  field.type,
                                                  swap_);
      }
      pos_ += at;
    }
  }

  std::string_view bytes_;
  size_t pos_;
  bool swap_;
  std::string_view name_;
};

// ----------------------------------------------------------------- ASCII

bool IsBlank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; }

std::string_view NextToken(std::string_view* rest) {
  size_t i = 0;
  while (i < rest->size() && IsBlank((*rest)[i])) ++i;
  size_t j = i;
  while (j < rest->size() && !IsBlank((*rest)[j])) ++j;
  const std::string_view token = rest->substr(i, j - i);
  rest->remove_prefix(j);
  return token;
}

// Parses a whole token as a float (or as a double narrowed to float).
bool ParseAsciiFloat(std::string_view token, PlyType type, float* value) {
  if (token.size() > 1 && token[0] == '+') token.remove_prefix(1);
  const char* end = token.data() + token.size();
  if (type == PlyType::kFloat32) {
    const auto result = std::from_chars(token.data(), end, *value);
    return result.ec == std::errc() && result.ptr == end;
  }
  double wide = 0.0;
  const auto result = std::from_chars(token.data(), end, wide);
  if (result.ec != std::errc() || result.ptr != end) return false;
  *value = NarrowToFloat(wide);
  return true;
}

bool ParseAsciiCount(std::string_view token, long long* value) {
  const char* end = token.data() + token.size();
  const auto result = std::from_chars(token.data(), end, *value);
  return result.ec == std::errc() && result.ptr == end && *value >= 0;
}

class AsciiReader {
 public:
  AsciiReader(std::string_view bytes, const PlyHeader& header, std::string_view name)
      : bytes_(bytes), pos_(header.data_offset), line_(header.lines), name_(name) {}

  // Reads (or skips) every row of `element`, one row a line. `field_of[j]` is
  // the index into `fields` of property j, or kNone. The fields have room for
  // `capacity` rows; later rows are parsed (so that their errors show) into a
  // scratch value, and cannot all be complete (see MaxVerticesFor).
  void ReadElement(const PlyElement& element,
                   std::string_view noun,
                   const std::vector<Field>& fields,
                   const std::vector<size_t>& field_of,
                   size_t capacity) {
    if (element.properties.empty()) return;
    for (uint64_t row = 0; row < element.count; ++row) {
      std::string_view text;
      PC_CHECK_INPUT(NextLine(&text),
                     "{}: the file ends early: {} {} of {} is missing (after line {})",
                     name_,
                     noun,
                     row,
                     element.count,
                     line_);
      ReadRow(element, noun, row, row < capacity, text, fields, field_of);
    }
  }

  // True if a non-blank line is left; `line` tells which.
  bool HasMoreData() {
    std::string_view text;
    return NextLine(&text);
  }
  size_t line() const { return line_; }

 private:
  bool NextLine(std::string_view* text) {
    while (pos_ < bytes_.size()) {
      size_t end = bytes_.find('\n', pos_);
      if (end == std::string_view::npos) end = bytes_.size();
      *text = bytes_.substr(pos_, end - pos_);
      pos_ = end + 1;
      ++line_;
      if (std::any_of(text->begin(), text->end(), [](char c) { return !IsBlank(c); })) {
        return true;
      }
    }
    pos_ = bytes_.size();
    return false;
  }

  void ReadRow(const PlyElement& element,
               std::string_view noun,
               uint64_t row,
               bool has_room,
               std::string_view text,
               const std::vector<Field>& fields,
               const std::vector<size_t>& field_of) {
    std::string_view rest = text;
    for (size_t j = 0; j < element.properties.size(); ++j) {
      const PlyProperty& property = element.properties[j];
      const std::string_view token = NextToken(&rest);
      PC_CHECK_INPUT(!token.empty(),
                     "{}:{}: {} {}: the line ends before property '{}' ({} properties expected)",
                     name_,
                     line_,
                     noun,
                     row,
                     property.name,
                     element.properties.size());
      if (property.is_list) {
        long long items = 0;
        PC_CHECK_INPUT(ParseAsciiCount(token, &items),
                       "{}:{}: {} {}: list length '{}' of '{}' is not a non-negative integer",
                       name_,
                       line_,
                       noun,
                       row,
                       token,
                       property.name);
        for (long long item = 0; item < items; ++item) {
          PC_CHECK_INPUT(!NextToken(&rest).empty(),
                         "{}:{}: {} {}: list '{}' has fewer than its {} items",
                         name_,
                         line_,
                         noun,
                         row,
                         property.name,
                         items);
        }
        continue;
      }
      if (field_of.empty() || field_of[j] == kNone) continue;
      const Field& field = fields[field_of[j]];
      float scratch = 0.0f;
      float* dst = has_room ? &field.dst[row * field.stride] : &scratch;
      PC_CHECK_INPUT(ParseAsciiFloat(token, field.type, dst),
                     "{}:{}: {} {}: '{}' is not a {} value for property '{}'",
                     name_,
                     line_,
                     noun,
                     row,
                     token,
                     PlyTypeName(field.type),
                     property.name);
    }
    PC_CHECK_INPUT(NextToken(&rest).empty(),
                   "{}:{}: {} {}: more values than the header's {} properties",
                   name_,
                   line_,
                   noun,
                   row,
                   element.properties.size());
  }

  std::string_view bytes_;
  size_t pos_;
  size_t line_;  // number of the last line taken
  std::string_view name_;
};

std::string RowNoun(const PlyElement& element, bool is_vertex) {
  return is_vertex ? std::string("vertex") : fmt::format("element '{}' row", element.name);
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
  PC_CHECK_INPUT(vertex_it != header.elements.end(),
                 "{}: the PLY header has no 'element vertex'",
                 name);
  const PlyElement& vertex = *vertex_it;
  const VertexProperties properties = MapVertexProperties(vertex, name);

  GaussianScene scene;
  scene.sh_degree = properties.sh_degree;
  // Allocate no more than the file can fill; a count beyond that is caught
  // (with the vertex where the data ran out) while reading.
  const size_t capacity = static_cast<size_t>(std::min<uint64_t>(
      vertex.count, MaxVerticesFor(header, vertex, bytes.size() - header.data_offset)));
  scene.Resize(capacity);
  const std::vector<Field> fields = BuildFields(properties, vertex, &scene);

  if (header.encoding == PlyEncoding::kAscii) {
    AsciiReader reader(bytes, header, name);
    std::vector<size_t> field_of(vertex.properties.size(), kNone);
    for (size_t f = 0; f < fields.size(); ++f) field_of[fields[f].property] = f;
    for (const PlyElement& element : header.elements) {
      const bool is_vertex = &element == &vertex;
      reader.ReadElement(element,
                         RowNoun(element, is_vertex),
                         is_vertex ? fields : std::vector<Field>{},
                         is_vertex ? field_of : std::vector<size_t>{},
                         capacity);
    }
    // Unreachable by the bound on capacity; kept so that no row is ever lost.
    PC_CHECK_INPUT(vertex.count <= capacity,
                   "{}: the file ends early: vertex {} of {} is missing",
                   name,
                   capacity,
                   vertex.count);
    PC_CHECK_INPUT(!reader.HasMoreData(),
                   "{}:{}: data after the last element (the header's counts are too small?)",
                   name,
                   reader.line());
  } else {
    BinaryReader reader(bytes, header, name);
    for (const PlyElement& element : header.elements) {
      const bool is_vertex = &element == &vertex;
      reader.ReadElement(element,
                         RowNoun(element, is_vertex),
                         is_vertex ? fields : std::vector<Field>{},
                         capacity);
    }
    const size_t trailing = reader.remaining();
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
