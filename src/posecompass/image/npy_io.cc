// NumPy .npy files (format version 1.0 written; 1.0 to 3.0 read), float32.
#include <fmt/format.h>

#include <bit>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <vector>

#include "posecompass/image/image_io.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/numbers.h"

namespace posecompass {
namespace {

constexpr std::string_view kMagic = "\x93NUMPY";
// numpy aligns the data to 64 bytes and leaves room for the first axis to
// grow to 21 digits; we write the same bytes numpy 1.24's np.save does.
constexpr size_t kAlignment = 64;
constexpr size_t kGrowthDigits = 21;

uint32_t ToLittleEndian(uint32_t bits) {
  if constexpr (std::endian::native == std::endian::big) {
    return (bits >> 24) | ((bits >> 8) & 0xff00u) | ((bits << 8) & 0xff0000u) | (bits << 24);
  }
  return bits;
}

std::string ShapeTuple(const std::vector<int>& shape) {
  std::string tuple = "(";
  for (size_t i = 0; i < shape.size(); ++i) {
    if (i > 0) tuple += ", ";
    tuple += std::to_string(shape[i]);
  }
  if (shape.size() == 1) tuple += ",";
  return tuple + ")";
}

// Value of `key` in the header dictionary: the text after "'key':" up to the
// next top-level comma (tuples are kept whole).
std::string_view DictValue(std::string_view dict, std::string_view key) {
  const std::string quoted = fmt::format("'{}'", key);
  size_t at = dict.find(quoted);
  if (at == std::string_view::npos) return {};
  at = dict.find(':', at + quoted.size());
  if (at == std::string_view::npos) return {};
  size_t end = at + 1;
  int depth = 0;
  for (; end < dict.size(); ++end) {
    const char c = dict[end];
    if (c == '(') ++depth;
    if (c == ')') --depth;
    if (depth == 0 && (c == ',' || c == '}')) break;
  }
  return Trim(dict.substr(at + 1, end - at - 1));
}

std::vector<int> ParseShape(std::string_view text, const std::string& name) {
  PC_CHECK_INPUT(text.size() >= 2 && text.front() == '(' && text.back() == ')',
                 "{}: .npy header has no shape tuple",
                 name);
  std::vector<int> shape;
  std::string_view rest = text.substr(1, text.size() - 2);
  while (!rest.empty()) {
    const size_t comma = rest.find(',');
    const std::string_view field = Trim(rest.substr(0, comma));
    rest = comma == std::string_view::npos ? std::string_view() : rest.substr(comma + 1);
    if (field.empty()) continue;  // the trailing comma of a 1-tuple
    const long long extent = ParseIntOrThrow(field, name + " .npy shape");
    PC_CHECK_INPUT(extent <= (1 << 30), "{}: .npy extent {} is too large", name, extent);
    shape.push_back(static_cast<int>(extent));
  }
  return shape;
}

}  // namespace

std::string NpyHeader(const std::vector<int>& shape) {
  std::string dict =
      fmt::format("{{'descr': '<f4', 'fortran_order': False, 'shape': {}, }}", ShapeTuple(shape));
  if (!shape.empty()) {
    const size_t digits = std::to_string(shape[0]).size();
    if (digits < kGrowthDigits) dict.append(kGrowthDigits - digits, ' ');
  }
  const size_t preamble = kMagic.size() + 2 + 2;  // magic, version, uint16 length
  const size_t unpadded = preamble + dict.size() + 1;
  dict.append((kAlignment - unpadded % kAlignment) % kAlignment, ' ');
  dict += '\n';
  const auto length = static_cast<uint16_t>(dict.size());
  std::string header(kMagic);
  header += '\x01';
  header += '\x00';
  header += static_cast<char>(length & 0xff);
  header += static_cast<char>(length >> 8);
  return header + dict;
}

void WriteNpy(const std::filesystem::path& path, const Image& image) {
  PC_ASSERT(image.data.size() == image.pixels() * image.channels,
            "{}: image buffer does not match its {}x{}x{} shape",
            path.string(),
            image.width,
            image.height,
            image.channels);
  std::vector<int> shape = {image.height, image.width};
  if (image.channels != 1) shape.push_back(image.channels);
  std::string bytes = NpyHeader(shape);
  const size_t offset = bytes.size();
  bytes.resize(offset + image.data.size() * sizeof(float));
  char* out = bytes.data() + offset;
  for (float value : image.data) {
    const uint32_t bits = ToLittleEndian(std::bit_cast<uint32_t>(value));
    std::memcpy(out, &bits, sizeof(bits));
    out += sizeof(bits);
  }
  WriteFileAtomic(path, bytes);
}

Image ReadNpy(const std::filesystem::path& path) {
  const std::string bytes = ReadTextFile(path);
  const std::string name = path.string();
  PC_CHECK_INPUT(bytes.size() >= 10 && std::string_view(bytes).substr(0, 6) == kMagic,
                 "{}: not a .npy file (bad magic)",
                 name);
  const auto major = static_cast<unsigned char>(bytes[6]);
  PC_CHECK_INPUT(major >= 1 && major <= 3, "{}: unsupported .npy version {}", name, major);
  size_t length_bytes = major == 1 ? 2 : 4;
  PC_CHECK_INPUT(bytes.size() >= 8 + length_bytes, "{}: .npy header is cut short", name);
  size_t header_length = 0;
  for (size_t i = 0; i < length_bytes; ++i) {
    header_length |= size_t{static_cast<unsigned char>(bytes[8 + i])} << (8 * i);
  }
  const size_t data_offset = 8 + length_bytes + header_length;
  PC_CHECK_INPUT(bytes.size() >= data_offset, "{}: .npy header is cut short", name);
  const std::string_view dict = std::string_view(bytes).substr(8 + length_bytes, header_length);

  const std::string_view descr = DictValue(dict, "descr");
  PC_CHECK_INPUT(descr == "'<f4'", "{}: .npy dtype is {}, expected '<f4' (float32)", name, descr);
  PC_CHECK_INPUT(DictValue(dict, "fortran_order") == "False",
                 "{}: Fortran-ordered .npy arrays are not supported",
                 name);
  const std::vector<int> shape = ParseShape(DictValue(dict, "shape"), name);
  PC_CHECK_INPUT(shape.size() == 2 || shape.size() == 3,
                 "{}: .npy shape {} is not [H, W] or [H, W, C]",
                 name,
                 ShapeTuple(shape));
  const int channels = shape.size() == 3 ? shape[2] : 1;
  const uint64_t expected = uint64_t{sizeof(float)} * static_cast<uint64_t>(shape[0]) *
                            static_cast<uint64_t>(shape[1]) * static_cast<uint64_t>(channels);
  PC_CHECK_INPUT(bytes.size() - data_offset == expected,
                 "{}: .npy holds {} data bytes, its shape {} needs {}",
                 name,
                 bytes.size() - data_offset,
                 ShapeTuple(shape),
                 expected);
  Image image(shape[1], shape[0], channels);
  const char* in = bytes.data() + data_offset;
  for (float& value : image.data) {
    uint32_t bits = 0;
    std::memcpy(&bits, in, sizeof(bits));
    value = std::bit_cast<float>(ToLittleEndian(bits));
    in += sizeof(bits);
  }
  return image;
}

}  // namespace posecompass
