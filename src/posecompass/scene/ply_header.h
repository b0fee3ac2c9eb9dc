// The header of a PLY file: encoding, elements and their properties, each
// with the header line it came from. Internal to the scene module.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace posecompass::scene_internal {

enum class PlyType { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };

// Bytes one value of `type` takes in a binary PLY.
int PlyTypeSize(PlyType type);
// The header's name for `type` ("float", "uchar", ...).
std::string_view PlyTypeName(PlyType type);

struct PlyProperty {
  std::string name;
  PlyType type = PlyType::kFloat32;  // of the value, or of each list item
  bool is_list = false;
  PlyType count_type = PlyType::kUint8;  // lists only: type of the leading item count
  size_t line = 0;                       // header line, 1-based
};

struct PlyElement {
  std::string name;
  uint64_t count = 0;
  std::vector<PlyProperty> properties;
  size_t line = 0;

  bool has_lists() const;
  // Bytes of one row when there are no lists; the least a row can take otherwise.
  size_t min_row_bytes() const;
};

enum class PlyEncoding { kAscii, kBinaryLittleEndian, kBinaryBigEndian };

struct PlyHeader {
  PlyEncoding encoding = PlyEncoding::kAscii;
  std::vector<PlyElement> elements;
  size_t data_offset = 0;  // first byte after the end_header line
  size_t lines = 0;        // lines in the header, end_header included
};

// Parses the header at the start of `bytes`; throws InputError
// "<name>:<line>: ..." for anything malformed.
PlyHeader ParsePlyHeader(std::string_view bytes, std::string_view name);

}  // namespace posecompass::scene_internal
