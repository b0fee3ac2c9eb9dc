// The data of a binary PLY (either byte order), after its header.
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstring>

#include "posecompass/scene/ply_rows.h"
#include "posecompass/util/error.h"

namespace posecompass::scene_internal {
namespace {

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
    case PlyType::kInt8:
      return LoadScalar<int8_t>(p, swap);
    case PlyType::kUint8:
      return LoadScalar<uint8_t>(p, swap);
    case PlyType::kInt16:
      return LoadScalar<int16_t>(p, swap);
    case PlyType::kUint16:
      return LoadScalar<uint16_t>(p, swap);
    case PlyType::kInt32:
      return LoadScalar<int32_t>(p, swap);
    case PlyType::kUint32:
      return LoadScalar<uint32_t>(p, swap);
    default:
      return -1;  // the header parser admits only integer count types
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
                   const std::vector<PlyField>& fields,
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
                     const std::vector<PlyField>& fields,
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
    pos_ += rows * stride;
    if (fields.empty() || rows == 0) return;
    // Row by row (each row is read once, from one or two cache lines); the
    // common float32 little-endian case is a plain copy.
    struct Copy {
      size_t offset;
      PlyType type;
      float* dst;
      size_t stride;
    };
    std::vector<Copy> copies;
    bool all_native_floats = !swap_;
    for (const PlyField& field : fields) {
      copies.push_back({offsets[field.property], field.type, field.At(0), field.stride});
      all_native_floats = all_native_floats && field.type == PlyType::kFloat32;
    }
    for (size_t r = 0; r < rows; ++r) {
      const char* row = data + r * stride;
      if (all_native_floats) {
        for (const Copy& c : copies) std::memcpy(c.dst + r * c.stride, row + c.offset, 4);
      } else {
        for (const Copy& c : copies) c.dst[r * c.stride] = LoadFloat(row + c.offset, c.type, swap_);
      }
    }
  }

  void ReadRowsWithLists(const PlyElement& element,
                         std::string_view noun,
                         const std::vector<PlyField>& fields,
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
      for (const PlyField& field : fields) {
        *field.At(row) = LoadFloat(rest.data() + offsets[field.property], field.type, swap_);
      }
      pos_ += at;
    }
  }

  std::string_view bytes_;
  size_t pos_;
  bool swap_;
  std::string_view name_;
};

}  // namespace

float NarrowToFloat(double value) {
  constexpr double kMax = std::numeric_limits<float>::max();
  if (value > kMax) return std::numeric_limits<float>::infinity();
  if (value < -kMax) return -std::numeric_limits<float>::infinity();
  return static_cast<float>(value);
}

std::string PlyRowNoun(const PlyElement& element, bool is_vertex) {
  return is_vertex ? std::string("vertex") : fmt::format("element '{}' row", element.name);
}

size_t ReadBinaryPlyData(std::string_view bytes,
                         const PlyHeader& header,
                         const PlyVertexTarget& target,
                         std::string_view name) {
  BinaryReader reader(bytes, header, name);
  for (const PlyElement& element : header.elements) {
    const bool is_vertex = &element == target.vertex;
    reader.ReadElement(element,
                       PlyRowNoun(element, is_vertex),
                       is_vertex ? target.fields : std::vector<PlyField>{},
                       target.capacity);
  }
  return reader.remaining();
}

}  // namespace posecompass::scene_internal
