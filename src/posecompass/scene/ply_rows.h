// Walking the data of a PLY file, binary or ASCII, after its header: every
// element is read or skipped, and the vertex element's Gaussian values go to
// their arrays. Every size is checked before it is read. Internal to the
// scene module.
#pragma once

#include <cstddef>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "posecompass/scene/ply_header.h"

namespace posecompass::scene_internal {

constexpr size_t kNoField = std::numeric_limits<size_t>::max();

// One Gaussian value of a vertex and where it goes.
struct PlyField {
  size_t property;  // index into the vertex element's properties
  PlyType type;     // kFloat32 or kFloat64
  float* base;      // the destination array (null while it is empty)
  size_t first;     // index of vertex 0's value in it
  size_t stride;    // floats between vertices

  // Only called for rows that have room, so `base` is never null here.
  float* At(size_t row) const { return base + first + row * stride; }
};

// Where the vertex values go: `fields`, with room for `capacity` vertices.
struct PlyVertexTarget {
  const PlyElement* vertex = nullptr;
  std::vector<PlyField> fields;
  size_t capacity = 0;
};

// Reads every element of a binary PLY; returns the number of bytes after the
// last one. Throws InputError naming `name` and the row where data ran out.
size_t ReadBinaryPlyData(std::string_view bytes,
                         const PlyHeader& header,
                         const PlyVertexTarget& target,
                         std::string_view name);

// Reads every element of an ASCII PLY, one row a line; throws InputError
// naming `name`, the line and the row for a malformed or missing row, and
// for data after the last element.
void ReadAsciiPlyData(std::string_view bytes,
                      const PlyHeader& header,
                      const PlyVertexTarget& target,
                      std::string_view name);

// A finite double beyond float's range becomes +/-inf (and is then rejected
// by the value checks), without relying on an out-of-range conversion.
float NarrowToFloat(double value);

// How messages call a row of `element`: "vertex" or "element 'face' row".
std::string PlyRowNoun(const PlyElement& element, bool is_vertex);

}  // namespace posecompass::scene_internal
