// Niantic .spz reader.
//
// Versions 2 and 3: one gzip stream holding a 16-byte header (magic "NGSP",
// version, point count, SH degree, fractional bits, flags, reserved) and then
// each attribute for all splats in turn: positions, alphas, colours, scales,
// rotations, SH. Version 4: a plain 32-byte header (the same fields plus the
// stream count and the byte offset of a table of contents), optional
// extension records, the table ([compressed size, uncompressed size] as
// uint64 pairs) and one zstd frame per non-empty attribute, in that order.
//
// Encodings: positions 24-bit signed fixed point with `fractional_bits`;
// alpha byte = sigmoid(opacity) * 255; colour byte = f_dc * 0.15 * 255 + 127.5;
// scale byte = (log scale + 10) * 16; rotation x y z w, version 2 as three
// bytes x y z (b / 127.5 - 1, w >= 0 rebuilt), version 3 on as the "smallest
// three" in 32 bits; SH (coefficient-major, colour channel inner) as
// (b - 128) / 128. Positions, rotations and SH are in a right-up-back frame:
// see docs/scene.md for the flip into the PLY frame.
#include <fmt/format.h>
#include <zlib.h>
#include <zstd.h>

#include <array>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "posecompass/scene/scene_checks.h"
#include "posecompass/scene/scene_io.h"
#include "posecompass/util/error.h"

namespace posecompass {
namespace {

constexpr uint32_t kMagic = 0x5053474e;  // "NGSP" little-endian
constexpr size_t kLegacyHeaderBytes = 16;
constexpr size_t kHeaderBytes = 32;
constexpr uint8_t kFlagHasExtensions = 0x2;
constexpr int kMaxFileShDegree = 4;
constexpr float kColorScale = 0.15f;
// No attribute data larger than this, or than the file could expand to,
// is ever allocated: deflate cannot exceed about 1032:1, and zstd streams
// of real splats stay far below 1024:1.
constexpr uint64_t kMinAllocationCap = 16ull << 20;
constexpr uint64_t kMaxExpansion = 1032;

enum Attribute { kPositions, kAlphas, kColors, kScales, kRotations, kSh, kAttributeCount };
constexpr std::array<const char*, kAttributeCount> kAttributeNames = {
    "positions", "alphas", "colours", "scales", "rotations", "spherical harmonics"};

struct Header {
  uint32_t version = 0;
  uint32_t points = 0;
  int sh_degree = 0;  // as stored, 0..4
  int fractional_bits = 0;
  uint8_t flags = 0;
};

uint32_t LoadU32(const unsigned char* p) {
  return static_cast<uint32_t>(p[0]) | static_cast<uint32_t>(p[1]) << 8 |
         static_cast<uint32_t>(p[2]) << 16 | static_cast<uint32_t>(p[3]) << 24;
}

uint64_t LoadU64(const unsigned char* p) {
  return static_cast<uint64_t>(LoadU32(p)) | static_cast<uint64_t>(LoadU32(p + 4)) << 32;
}

// Fields shared by both header layouts (bytes 0..15).
Header ParseCommonHeader(const unsigned char* p, std::string_view name) {
  PC_CHECK_INPUT(LoadU32(p) == kMagic, "{}: not an SPZ file (no NGSP magic)", name);
  Header header;
  header.version = LoadU32(p + 4);
  header.points = LoadU32(p + 8);
  header.sh_degree = p[12];
  header.fractional_bits = p[13];
  header.flags = p[14];
  PC_CHECK_INPUT(header.sh_degree <= kMaxFileShDegree,
                 "{}: SPZ SH degree {} (expected 0..4)",
                 name,
                 header.sh_degree);
  PC_CHECK_INPUT(header.fractional_bits <= 23,
                 "{}: SPZ fractional bits {} (expected 0..23)",
                 name,
                 header.fractional_bits);
  return header;
}

int ShDimension(int degree) { return (degree + 1) * (degree + 1) - 1; }

// Bytes of each attribute for the header's splats.
std::array<uint64_t, kAttributeCount> AttributeBytes(const Header& header) {
  const uint64_t n = header.points;
  return {9 * n,
          n,
          3 * n,
          3 * n,
          (header.version >= 3 ? 4 : 3) * n,
          3 * static_cast<uint64_t>(ShDimension(header.sh_degree)) * n};
}

void CheckAllocation(uint64_t total, uint64_t file_bytes, std::string_view name, uint32_t points) {
  const uint64_t cap = std::max(kMinAllocationCap, file_bytes * kMaxExpansion);
  PC_CHECK_INPUT(total <= cap,
                 "{}: the SPZ header claims {} splats ({} bytes of attributes), more than a "
                 "{}-byte file can hold",
                 name,
                 points,
                 total,
                 file_bytes);
}

// ------------------------------------------------------------ decompression

// A gzip stream read in pieces, so that no more is inflated than asked for.
class GzipReader {
 public:
  GzipReader(std::string_view bytes, std::string_view name) : name_(name) {
    stream_.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(bytes.data()));
    stream_.avail_in = static_cast<uInt>(bytes.size());
    PC_CHECK_INPUT(inflateInit2(&stream_, 16 + MAX_WBITS) == Z_OK,
                   "{}: cannot start gzip decompression",
                   name_);
  }
  ~GzipReader() { inflateEnd(&stream_); }
  GzipReader(const GzipReader&) = delete;
  GzipReader& operator=(const GzipReader&) = delete;

  // Inflates up to `size` bytes into `out`; returns how many came (fewer at
  // the end of the stream or of the input).
  size_t Read(unsigned char* out, size_t size) {
    size_t produced = 0;
    while (produced < size && !ended_) {
      const size_t chunk = std::min<size_t>(size - produced, 1u << 30);
      stream_.next_out = out + produced;
      stream_.avail_out = static_cast<uInt>(chunk);
      const int result = inflate(&stream_, Z_NO_FLUSH);
      produced += chunk - stream_.avail_out;
      if (result == Z_STREAM_END) {
        ended_ = true;
      } else if (result == Z_BUF_ERROR ||
                 (result == Z_OK && stream_.avail_in == 0 && stream_.avail_out != 0)) {
        // No progress possible: the input ran out before the stream's end.
        truncated_ = true;
        break;
      } else if (result != Z_OK) {
        ThrowInputError("{}: corrupt gzip data ({})",
                        name_,
                        stream_.msg != nullptr ? stream_.msg : "inflate failed");
      }
    }
    return produced;
  }

  bool truncated() const { return truncated_; }

 private:
  z_stream stream_{};
  std::string_view name_;
  bool ended_ = false;
  bool truncated_ = false;
};

// Where a legacy payload of `got` bytes ran out: "the rotations of splat 12".
std::string WhereDataEnds(const std::array<uint64_t, kAttributeCount>& sizes,
                          uint64_t got,
                          uint32_t points) {
  uint64_t start = 0;
  for (int a = 0; a < kAttributeCount; ++a) {
    if (got < start + sizes[a]) {
      const uint64_t per_splat = sizes[a] / points;
      return fmt::format(
          "the {} of splat {} of {}", kAttributeNames[a], (got - start) / per_splat, points);
    }
    start += sizes[a];
  }
  return "the data";
}

using Streams = std::array<std::vector<unsigned char>, kAttributeCount>;

Streams ReadLegacy(std::string_view bytes,
                   std::string_view name,
                   Header* header,
                   SceneReadSummary* summary) {
  GzipReader gzip(bytes, name);
  std::array<unsigned char, kLegacyHeaderBytes> raw{};
  const size_t got_header = gzip.Read(raw.data(), raw.size());
  PC_CHECK_INPUT(got_header == raw.size(),
                 "{}: the file ends early: the SPZ header is cut off ({} of 16 bytes)",
                 name,
                 got_header);
  *header = ParseCommonHeader(raw.data(), name);
  PC_CHECK_INPUT(header->version >= 2 && header->version <= 3,
                 "{}: SPZ version {} in a gzip stream (versions 2 and 3 are gzip, 4 is NGSP "
                 "with zstd; version 1 is not supported)",
                 name,
                 header->version);
  const auto sizes = AttributeBytes(*header);
  uint64_t total = 0;
  for (uint64_t size : sizes) total += size;
  CheckAllocation(total, bytes.size(), name, header->points);

  Streams streams;
  uint64_t got = 0;
  for (int a = 0; a < kAttributeCount; ++a) {
    streams[a].resize(static_cast<size_t>(sizes[a]));
    const size_t read = gzip.Read(streams[a].data(), streams[a].size());
    got += read;
    PC_CHECK_INPUT(read == streams[a].size(),
                   "{}: the file ends early: {} is missing{}",
                   name,
                   WhereDataEnds(sizes, got, header->points),
                   gzip.truncated() ? " (the gzip stream is cut off)" : "");
  }
  unsigned char extra = 0;
  if (gzip.Read(&extra, 1) > 0) {
    scene_internal::AddWarning(
        summary,
        (header->flags & kFlagHasExtensions)
            ? fmt::format("{}: SPZ extensions ignored", name)
            : fmt::format("{}: data after the last attribute ignored (the header's count of {} "
                          "splats may be wrong)",
                          name,
                          header->points));
  } else if (gzip.truncated()) {
    scene_internal::AddWarning(summary,
                               fmt::format("{}: the gzip stream ends without its trailer", name));
  }
  return streams;
}

Streams ReadZstd(std::string_view bytes,
                 std::string_view name,
                 Header* header,
                 SceneReadSummary* summary) {
  const auto* data = reinterpret_cast<const unsigned char*>(bytes.data());
  PC_CHECK_INPUT(bytes.size() >= kHeaderBytes,
                 "{}: the file ends early: the SPZ header is cut off ({} of 32 bytes)",
                 name,
                 bytes.size());
  *header = ParseCommonHeader(data, name);
  PC_CHECK_INPUT(header->version == 4,
                 "{}: SPZ version {} after a plain NGSP header (expected 4; versions 2 and 3 are "
                 "gzip streams)",
                 name,
                 header->version);
  const unsigned stream_count = data[15];
  const uint64_t toc_offset = LoadU32(data + 16);
  PC_CHECK_INPUT(toc_offset >= kHeaderBytes && toc_offset <= bytes.size() &&
                     stream_count * 16ull <= bytes.size() - toc_offset,
                 "{}: the file ends early: the SPZ table of contents ({} streams at byte {}) lies "
                 "outside the {}-byte file",
                 name,
                 stream_count,
                 toc_offset,
                 bytes.size());
  if (header->flags & kFlagHasExtensions) {
    scene_internal::AddWarning(summary, fmt::format("{}: SPZ extensions ignored", name));
  }

  const auto sizes = AttributeBytes(*header);
  uint64_t total = 0;
  std::vector<int> present;  // attributes that have a stream, in order
  for (int a = 0; a < kAttributeCount; ++a) {
    total += sizes[a];
    if (sizes[a] > 0) present.push_back(a);
  }
  PC_CHECK_INPUT(stream_count == present.size(),
                 "{}: {} SPZ streams, expected {} for {} splats of SH degree {}",
                 name,
                 stream_count,
                 present.size(),
                 header->points,
                 header->sh_degree);
  CheckAllocation(total, bytes.size(), name, header->points);

  Streams streams;
  uint64_t offset = toc_offset + 16ull * stream_count;
  for (unsigned s = 0; s < stream_count; ++s) {
    const int a = present[s];
    const uint64_t compressed = LoadU64(data + toc_offset + 16ull * s);
    const uint64_t uncompressed = LoadU64(data + toc_offset + 16ull * s + 8);
    PC_CHECK_INPUT(uncompressed == sizes[a],
                   "{}: SPZ stream {} ({}) holds {} bytes, expected {} for {} splats",
                   name,
                   s,
                   kAttributeNames[a],
                   uncompressed,
                   sizes[a],
                   header->points);
    PC_CHECK_INPUT(compressed <= bytes.size() - offset,
                   "{}: the file ends early: SPZ stream {} ({}) needs {} bytes at byte {}, the "
                   "file has {}",
                   name,
                   s,
                   kAttributeNames[a],
                   compressed,
                   offset,
                   bytes.size());
    streams[a].resize(static_cast<size_t>(sizes[a]));
    const size_t result = ZSTD_decompress(
        streams[a].data(), streams[a].size(), data + offset, static_cast<size_t>(compressed));
    PC_CHECK_INPUT(!ZSTD_isError(result),
                   "{}: SPZ stream {} ({}) is corrupt: {}",
                   name,
                   s,
                   kAttributeNames[a],
                   ZSTD_getErrorName(result));
    PC_CHECK_INPUT(result == streams[a].size(),
                   "{}: SPZ stream {} ({}) decompresses to {} bytes, expected {}",
                   name,
                   s,
                   kAttributeNames[a],
                   result,
                   streams[a].size());
    offset += compressed;
  }
  if (offset != bytes.size()) {
    scene_internal::AddWarning(
        summary,
        fmt::format("{}: {} bytes after the last SPZ stream ignored", name, bytes.size() - offset));
  }
  return streams;
}

// ------------------------------------------------------------------ decoding

// The sign that SH coefficient k (graphdeco order) takes when y and z are
// negated: the basis functions odd in (y, z) together change sign.
//   band 1 (k = 1..3):  y, z, x                              -> - - +
//   band 2 (k = 4..8):  xy, yz, 3z^2-1, xz, x^2-y^2           -> - + + - +
//   band 3 (k = 9..15): y(3x^2-y^2), xyz, y(5z^2-1), z(5z^2-3),
//                       x(5z^2-1), z(x^2-y^2), x(x^2-3y^2)    -> - + - - + - +
constexpr std::array<float, 16> kShFlip = {1, -1, -1, 1, -1, 1, 1, -1, 1, -1, 1, -1, -1, 1, -1, 1};

// Rotation x y z w, right-up-back frame, from the "smallest three" encoding:
// 2 bits for the index of the largest component, then for each other
// component (highest index in the lowest bits) a sign bit and 9 bits of
// magnitude in units of (1/sqrt 2) / 511.
std::array<float, 4> UnpackSmallestThree(const unsigned char* p) {
  uint32_t bits = LoadU32(p);
  const int largest = static_cast<int>(bits >> 30);
  std::array<float, 4> q{};
  float sum = 0.0f;
  constexpr float kUnit = 0.70710678118654752f / 511.0f;
  for (int i = 3; i >= 0; --i) {
    if (i == largest) continue;
    const float magnitude = static_cast<float>(bits & 511u) * kUnit;
    q[i] = (bits & 512u) ? -magnitude : magnitude;
    sum += q[i] * q[i];
    bits >>= 10;
  }
  q[largest] = std::sqrt(std::max(0.0f, 1.0f - sum));
  return q;
}

// Version 2: x y z as bytes, w >= 0 rebuilt from the unit length.
std::array<float, 4> UnpackFirstThree(const unsigned char* p) {
  std::array<float, 4> q{};
  float sum = 0.0f;
  for (int i = 0; i < 3; ++i) {
    q[i] = static_cast<float>(p[i]) / 127.5f - 1.0f;
    sum += q[i] * q[i];
  }
  q[3] = std::sqrt(std::max(0.0f, 1.0f - sum));
  return q;
}

GaussianScene Decode(const Header& header,
                     const Streams& streams,
                     SceneReadSummary* summary,
                     std::string_view name) {
  GaussianScene scene;
  scene.sh_degree = std::min(header.sh_degree, 3);
  if (header.sh_degree > 3) {
    scene_internal::AddWarning(
        summary, fmt::format("{}: SPZ SH degree 4 coefficients dropped (degree 3 kept)", name));
  }
  const size_t n = header.points;
  scene.Resize(n);
  const float position_unit = 1.0f / static_cast<float>(1 << header.fractional_bits);
  const std::array<float, 3> flip = {1.0f, -1.0f, -1.0f};  // right-up-back -> PLY frame
  const unsigned char* positions = streams[kPositions].data();
  for (size_t i = 0; i < 3 * n; ++i) {
    const unsigned char* p = positions + 3 * i;
    int32_t fixed = static_cast<int32_t>(p[0] | p[1] << 8 | p[2] << 16);
    if (fixed & 0x800000) fixed -= 1 << 24;  // sign of the 24-bit value
    scene.positions[i] = flip[i % 3] * static_cast<float>(fixed) * position_unit;
  }
  for (size_t i = 0; i < n; ++i) {
    scene.opacity_logits[i] = scene_internal::OpacityLogitFromByte(streams[kAlphas][i]);
  }
  const size_t k_count = static_cast<size_t>(scene.sh_coefficients());
  for (size_t i = 0; i < n; ++i) {
    for (size_t c = 0; c < 3; ++c) {
      const float byte = streams[kColors][3 * i + c];
      scene.sh[(3 * i + c) * k_count] = (byte / 255.0f - 0.5f) / kColorScale;
    }
  }
  for (size_t i = 0; i < 3 * n; ++i) {
    scene.log_scales[i] = static_cast<float>(streams[kScales][i]) / 16.0f - 10.0f;
  }
  const bool smallest_three = header.version >= 3;
  for (size_t i = 0; i < n; ++i) {
    const std::array<float, 4> q = smallest_three ? UnpackSmallestThree(&streams[kRotations][4 * i])
                                                  : UnpackFirstThree(&streams[kRotations][3 * i]);
    float* rotation = &scene.rotations[4 * i];  // w x y z
    rotation[0] = q[3];
    rotation[1] = q[0];
    rotation[2] = -q[1];
    rotation[3] = -q[2];
  }
  const size_t file_dim = static_cast<size_t>(ShDimension(header.sh_degree));
  for (size_t i = 0; i < n; ++i) {
    const unsigned char* sh = streams[kSh].data() + 3 * file_dim * i;  // [dim, 3]
    for (size_t k = 1; k < k_count; ++k) {
      for (size_t c = 0; c < 3; ++c) {
        const float value = (static_cast<float>(sh[3 * (k - 1) + c]) - 128.0f) / 128.0f;
        scene.sh[(3 * i + c) * k_count + k] = kShFlip[k] * value;
      }
    }
  }
  return scene;
}

}  // namespace

GaussianScene ReadSpzFromMemory(std::string_view bytes,
                                std::string_view name,
                                const SceneReadOptions& options,
                                SceneReadSummary* summary) {
  if (summary != nullptr) *summary = SceneReadSummary{};
  PC_CHECK_INPUT(bytes.size() >= 4, "{}: not an SPZ file ({} bytes)", name, bytes.size());
  const auto* data = reinterpret_cast<const unsigned char*>(bytes.data());
  Header header;
  Streams streams;
  if (data[0] == 0x1f && data[1] == 0x8b) {
    streams = ReadLegacy(bytes, name, &header, summary);
  } else if (LoadU32(data) == kMagic) {
    streams = ReadZstd(bytes, name, &header, summary);
  } else {
    ThrowInputError("{}: not an SPZ file (neither gzip nor NGSP magic)", name);
  }
  GaussianScene scene = Decode(header, streams, summary, name);
  if (scene.size() == 0) scene_internal::AddWarning(summary, fmt::format("{}: no splats", name));
  if (summary != nullptr) summary->format = SceneFormat::kSpz;
  scene_internal::CheckValues(&scene, name, "splat", options, summary);
  return scene;
}

}  // namespace posecompass
