// The data of an ASCII PLY, after its header: one row a line.
#include <algorithm>
#include <charconv>
#include <cstdint>

#include "posecompass/scene/ply_rows.h"
#include "posecompass/util/error.h"

namespace posecompass::scene_internal {
namespace {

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
  // the index into `fields` of property j, or kNoField. The fields have room for
  // `capacity` rows; later rows are parsed (so that their errors show) into a
  // scratch value, and cannot all be complete (see MaxVerticesFor).
  void ReadElement(const PlyElement& element,
                   std::string_view noun,
                   const std::vector<PlyField>& fields,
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
               const std::vector<PlyField>& fields,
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
      if (field_of.empty() || field_of[j] == kNoField) continue;
      const PlyField& field = fields[field_of[j]];
      float scratch = 0.0f;
      float* dst = has_room ? field.At(row) : &scratch;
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

}  // namespace

void ReadAsciiPlyData(std::string_view bytes,
                      const PlyHeader& header,
                      const PlyVertexTarget& target,
                      std::string_view name) {
  AsciiReader reader(bytes, header, name);
  std::vector<size_t> field_of(target.vertex->properties.size(), kNoField);
  for (size_t f = 0; f < target.fields.size(); ++f) field_of[target.fields[f].property] = f;
  for (const PlyElement& element : header.elements) {
    const bool is_vertex = &element == target.vertex;
    reader.ReadElement(element,
                       PlyRowNoun(element, is_vertex),
                       is_vertex ? target.fields : std::vector<PlyField>{},
                       is_vertex ? field_of : std::vector<size_t>{},
                       target.capacity);
  }
  // Unreachable by the bound on the capacity; kept so that no row is ever lost.
  PC_CHECK_INPUT(target.vertex->count <= target.capacity,
                 "{}: the file ends early: vertex {} of {} is missing",
                 name,
                 target.capacity,
                 target.vertex->count);
  PC_CHECK_INPUT(!reader.HasMoreData(),
                 "{}:{}: data after the last element (the header's counts are too small?)",
                 name,
                 reader.line());
}

}  // namespace posecompass::scene_internal
