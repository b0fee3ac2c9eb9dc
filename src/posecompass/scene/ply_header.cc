#include "posecompass/scene/ply_header.h"

#include <array>
#include <charconv>
#include <optional>

#include "posecompass/util/error.h"

namespace posecompass::scene_internal {
namespace {

struct TypeName {
  std::string_view name;
  PlyType type;
};

// Both the classic and the sized spellings of every PLY type.
constexpr std::array<TypeName, 16> kTypeNames = {{
    {"char", PlyType::kInt8},
    {"int8", PlyType::kInt8},
    {"uchar", PlyType::kUint8},
    {"uint8", PlyType::kUint8},
    {"short", PlyType::kInt16},
    {"int16", PlyType::kInt16},
    {"ushort", PlyType::kUint16},
    {"uint16", PlyType::kUint16},
    {"int", PlyType::kInt32},
    {"int32", PlyType::kInt32},
    {"uint", PlyType::kUint32},
    {"uint32", PlyType::kUint32},
    {"float", PlyType::kFloat32},
    {"float32", PlyType::kFloat32},
    {"double", PlyType::kFloat64},
    {"float64", PlyType::kFloat64},
}};

std::optional<PlyType> LookUpType(std::string_view name) {
  for (const TypeName& entry : kTypeNames) {
    if (entry.name == name) return entry.type;
  }
  return std::nullopt;
}

// Splits a header line on spaces and tabs (at most `kMaxTokens` kept, the
// count of all is returned so extra words are still detected).
constexpr size_t kMaxTokens = 6;
size_t Tokenize(std::string_view line, std::array<std::string_view, kMaxTokens>* tokens) {
  size_t count = 0;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    size_t j = i;
    while (j < line.size() && line[j] != ' ' && line[j] != '\t') ++j;
    if (j > i) {
      if (count < kMaxTokens) (*tokens)[count] = line.substr(i, j - i);
      ++count;
    }
    i = j;
  }
  return count;
}

class HeaderParser {
 public:
  HeaderParser(std::string_view bytes, std::string_view name) : bytes_(bytes), name_(name) {}

  PlyHeader Parse() {
    PC_CHECK_INPUT(bytes_.starts_with("ply\n") || bytes_.starts_with("ply\r\n"),
                   "{}: not a PLY file (it does not start with a 'ply' line)",
                   name_);
    NextLine();
    bool have_format = false;
    while (true) {
      const std::string_view line = NextLine();
      std::array<std::string_view, kMaxTokens> t;
      const size_t n = Tokenize(line, &t);
      if (n == 0) continue;
      const std::string_view keyword = t[0];
      if (keyword == "comment" || keyword == "obj_info") continue;
      if (keyword == "end_header") {
        PC_CHECK_INPUT(n == 1, "{}:{}: unexpected words after end_header", name_, line_number_);
        PC_CHECK_INPUT(have_format, "{}:{}: the header has no format line", name_, line_number_);
        break;
      }
      if (keyword == "format") {
        PC_CHECK_INPUT(!have_format, "{}:{}: a second format line", name_, line_number_);
        ParseFormat(t, n);
        have_format = true;
      } else if (keyword == "element") {
        ParseElement(t, n);
      } else if (keyword == "property") {
        ParseProperty(t, n);
      } else {
        ThrowInputError("{}:{}: unknown PLY header keyword '{}'", name_, line_number_, keyword);
      }
    }
    header_.data_offset = pos_;
    header_.lines = line_number_;
    return std::move(header_);
  }

 private:
  // The next line without its '\n' (and '\r'); throws when the header runs out.
  std::string_view NextLine() {
    PC_CHECK_INPUT(pos_ < bytes_.size(),
                   "{}: the file ends inside the PLY header (no end_header line)",
                   name_);
    const size_t end = bytes_.find('\n', pos_);
    PC_CHECK_INPUT(end != std::string_view::npos,
                   "{}:{}: the file ends inside the PLY header (no end_header line)",
                   name_,
                   line_number_ + 1);
    std::string_view line = bytes_.substr(pos_, end - pos_);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos_ = end + 1;
    ++line_number_;
    return line;
  }

  void ParseFormat(const std::array<std::string_view, kMaxTokens>& t, size_t n) {
    PC_CHECK_INPUT(n == 3, "{}:{}: expected 'format <encoding> 1.0'", name_, line_number_);
    if (t[1] == "ascii") {
      header_.encoding = PlyEncoding::kAscii;
    } else if (t[1] == "binary_little_endian") {
      header_.encoding = PlyEncoding::kBinaryLittleEndian;
    } else if (t[1] == "binary_big_endian") {
      header_.encoding = PlyEncoding::kBinaryBigEndian;
    } else {
      ThrowInputError(
          "{}:{}: unknown PLY format '{}' (expected ascii, binary_little_endian or "
          "binary_big_endian)",
          name_,
          line_number_,
          t[1]);
    }
    PC_CHECK_INPUT(t[2] == "1.0", "{}:{}: unknown PLY version '{}'", name_, line_number_, t[2]);
  }

  void ParseElement(const std::array<std::string_view, kMaxTokens>& t, size_t n) {
    PC_CHECK_INPUT(n == 3, "{}:{}: expected 'element <name> <count>'", name_, line_number_);
    PlyElement element;
    element.name = std::string(t[1]);
    element.line = line_number_;
    const std::string_view count = t[2];
    const auto result = std::from_chars(count.data(), count.data() + count.size(), element.count);
    PC_CHECK_INPUT(result.ec == std::errc() && result.ptr == count.data() + count.size(),
                   "{}:{}: element count '{}' is not a non-negative integer",
                   name_,
                   line_number_,
                   count);
    for (const PlyElement& other : header_.elements) {
      PC_CHECK_INPUT(other.name != element.name,
                     "{}:{}: element '{}' appears twice (first at line {})",
                     name_,
                     line_number_,
                     element.name,
                     other.line);
    }
    header_.elements.push_back(std::move(element));
  }

  PlyType Type(std::string_view word) const {
    const std::optional<PlyType> type = LookUpType(word);
    PC_CHECK_INPUT(type.has_value(), "{}:{}: unknown PLY type '{}'", name_, line_number_, word);
    return *type;
  }

  void ParseProperty(const std::array<std::string_view, kMaxTokens>& t, size_t n) {
    PC_CHECK_INPUT(
        !header_.elements.empty(), "{}:{}: property before any element", name_, line_number_);
    PlyProperty property;
    property.line = line_number_;
    if (n >= 2 && t[1] == "list") {
      PC_CHECK_INPUT(n == 5,
                     "{}:{}: expected 'property list <count type> <item type> <name>'",
                     name_,
                     line_number_);
      property.is_list = true;
      property.count_type = Type(t[2]);
      PC_CHECK_INPUT(
          property.count_type != PlyType::kFloat32 && property.count_type != PlyType::kFloat64,
          "{}:{}: a list count must have an integer type, not {}",
          name_,
          line_number_,
          t[2]);
      property.type = Type(t[3]);
      property.name = std::string(t[4]);
    } else {
      PC_CHECK_INPUT(n == 3, "{}:{}: expected 'property <type> <name>'", name_, line_number_);
      property.type = Type(t[1]);
      property.name = std::string(t[2]);
    }
    PlyElement& element = header_.elements.back();
    for (const PlyProperty& other : element.properties) {
      PC_CHECK_INPUT(other.name != property.name,
                     "{}:{}: property '{}' appears twice in element '{}' (first at line {})",
                     name_,
                     line_number_,
                     property.name,
                     element.name,
                     other.line);
    }
    element.properties.push_back(std::move(property));
  }

  std::string_view bytes_;
  std::string_view name_;
  size_t pos_ = 0;
  size_t line_number_ = 0;
  PlyHeader header_;
};

}  // namespace

int PlyTypeSize(PlyType type) {
  switch (type) {
    case PlyType::kInt8:
    case PlyType::kUint8:
      return 1;
    case PlyType::kInt16:
    case PlyType::kUint16:
      return 2;
    case PlyType::kInt32:
    case PlyType::kUint32:
    case PlyType::kFloat32:
      return 4;
    case PlyType::kFloat64:
      return 8;
  }
  return 0;
}

std::string_view PlyTypeName(PlyType type) {
  switch (type) {
    case PlyType::kInt8:
      return "char";
    case PlyType::kUint8:
      return "uchar";
    case PlyType::kInt16:
      return "short";
    case PlyType::kUint16:
      return "ushort";
    case PlyType::kInt32:
      return "int";
    case PlyType::kUint32:
      return "uint";
    case PlyType::kFloat32:
      return "float";
    case PlyType::kFloat64:
      return "double";
  }
  return "?";
}

bool PlyElement::has_lists() const {
  for (const PlyProperty& property : properties) {
    if (property.is_list) return true;
  }
  return false;
}

size_t PlyElement::min_row_bytes() const {
  size_t bytes = 0;
  for (const PlyProperty& property : properties) {
    bytes +=
        static_cast<size_t>(PlyTypeSize(property.is_list ? property.count_type : property.type));
  }
  return bytes;
}

PlyHeader ParsePlyHeader(std::string_view bytes, std::string_view name) {
  return HeaderParser(bytes, name).Parse();
}

}  // namespace posecompass::scene_internal
