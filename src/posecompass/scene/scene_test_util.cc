#include "posecompass/scene/scene_test_util.h"

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <zlib.h>
#include <zstd.h>

#include <algorithm>
#include <array>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>
#include <random>

namespace posecompass::testing {
namespace {

// The scene's value of property `name` for Gaussian i; made up for other names.
double SceneValue(const GaussianScene& scene, size_t i, const std::string& name, bool* known) {
  *known = true;
  const int k_count = scene.sh_coefficients();
  const auto sh = [&](int c, int k) { return scene.sh[(3 * i + c) * k_count + k]; };
  static const std::array<std::string, 3> kAxes = {"x", "y", "z"};
  for (int a = 0; a < 3; ++a) {
    if (name == kAxes[a]) return scene.positions[3 * i + a];
    if (name == fmt::format("scale_{}", a)) return scene.log_scales[3 * i + a];
    if (name == fmt::format("f_dc_{}", a)) return sh(a, 0);
  }
  for (int a = 0; a < 4; ++a) {
    if (name == fmt::format("rot_{}", a)) return scene.rotations[4 * i + a];
  }
  if (name == "opacity") return scene.opacity_logits[i];
  if (name.starts_with("f_rest_") && k_count > 1) {
    const int j = std::stoi(name.substr(7));
    if (j < 3 * (k_count - 1)) return sh(j / (k_count - 1), j % (k_count - 1) + 1);
  }
  *known = false;
  return static_cast<double>(i % 100);
}

bool IsFloatType(const std::string& type) {
  return type == "float" || type == "float32" || type == "double" || type == "float64";
}

class PlyWriter {
 public:
  explicit PlyWriter(const std::string& format)
      : ascii_(format == "ascii"), big_endian_(format == "binary_big_endian") {}

  // One value of `type`; in ASCII each value is followed by a space.
  void Value(const std::string& type, double value) {
    if (ascii_) {
      std::array<char, 64> buffer{};
      char* end;
      if (type == "float" || type == "float32") {
        end = std::to_chars(buffer.data(), buffer.data() + buffer.size(), static_cast<float>(value))
                  .ptr;
      } else if (IsFloatType(type)) {
        end = std::to_chars(buffer.data(), buffer.data() + buffer.size(), value).ptr;
      } else {
        end = std::to_chars(
                  buffer.data(), buffer.data() + buffer.size(), static_cast<long long>(value))
                  .ptr;
      }
      out_.append(buffer.data(), end);
      out_ += ' ';
      return;
    }
    if (type == "float" || type == "float32") return Raw(static_cast<float>(value));
    if (type == "double" || type == "float64") return Raw(value);
    if (type == "char" || type == "int8") return Raw(static_cast<int8_t>(value));
    if (type == "uchar" || type == "uint8") return Raw(static_cast<uint8_t>(value));
    if (type == "short" || type == "int16") return Raw(static_cast<int16_t>(value));
    if (type == "ushort" || type == "uint16") return Raw(static_cast<uint16_t>(value));
    if (type == "int" || type == "int32") return Raw(static_cast<int32_t>(value));
    if (type == "uint" || type == "uint32") return Raw(static_cast<uint32_t>(value));
    ADD_FAILURE() << "unknown type " << type;
  }

  void EndRow() {
    if (!ascii_) return;
    if (!out_.empty() && out_.back() == ' ') out_.back() = '\n';
  }

  void Row(const std::vector<PlyProperty>& properties, size_t row) {
    for (const PlyProperty& p : properties) {
      if (p.is_list) {
        const size_t items = row % 3;
        Value(p.count_type, static_cast<double>(items));
        for (size_t k = 0; k < items; ++k) Value(p.type, static_cast<double>((row + k) % 100));
      } else {
        Value(p.type, static_cast<double>(row % 100) * 0.5);
      }
    }
    EndRow();
  }

  std::string& out() { return out_; }

 private:
  template <typename T>
  void Raw(T value) {
    std::array<char, sizeof(T)> bytes;
    std::memcpy(bytes.data(), &value, sizeof(T));
    if (big_endian_) std::reverse(bytes.begin(), bytes.end());
    out_.append(bytes.data(), bytes.size());
  }

  bool ascii_;
  bool big_endian_;
  std::string out_;
};

std::string PropertyLine(const PlyProperty& p) {
  if (p.is_list) return fmt::format("property list {} {} {}", p.count_type, p.type, p.name);
  return fmt::format("property {} {}", p.type, p.name);
}

// ------------------------------------------------------------------ SPZ

uint8_t ToByte(double value) {
  return static_cast<uint8_t>(std::clamp(std::round(value), 0.0, 255.0));
}

void PutU32(std::string* out, uint32_t value) {
  for (int b = 0; b < 4; ++b) out->push_back(static_cast<char>((value >> (8 * b)) & 0xff));
}

void PutU64(std::string* out, uint64_t value) {
  PutU32(out, static_cast<uint32_t>(value));
  PutU32(out, static_cast<uint32_t>(value >> 32));
}

}  // namespace

std::string Gzip(const std::string& data) {
  z_stream stream{};
  EXPECT_EQ(deflateInit2(&stream, 6, Z_DEFLATED, 16 + MAX_WBITS, 8, Z_DEFAULT_STRATEGY), Z_OK);
  std::string out(deflateBound(&stream, data.size()) + 64, '\0');
  stream.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data.data()));
  stream.avail_in = static_cast<uInt>(data.size());
  stream.next_out = reinterpret_cast<Bytef*>(out.data());
  stream.avail_out = static_cast<uInt>(out.size());
  EXPECT_EQ(deflate(&stream, Z_FINISH), Z_STREAM_END);
  out.resize(stream.total_out);
  deflateEnd(&stream);
  return out;
}

std::string ZstdFrame(const std::string& data) {
  std::string out(ZSTD_compressBound(data.size()), '\0');
  const size_t size = ZSTD_compress(out.data(), out.size(), data.data(), data.size(), 3);
  EXPECT_FALSE(ZSTD_isError(size));
  out.resize(size);
  return out;
}

namespace {
// Signs of SH coefficients 1..15 under y, z -> -y, -z (see spz_reader.cc).
constexpr std::array<int, 16> kShFlip = {1, -1, -1, 1, -1, 1, 1, -1, 1, -1, 1, -1, -1, 1, -1, 1};
}  // namespace

GaussianScene RandomScene(size_t n, int sh_degree, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> unit(-1.0f, 1.0f);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  GaussianScene scene;
  scene.sh_degree = sh_degree;
  scene.Resize(n);
  for (float& v : scene.positions) v = 2.0f * unit(rng);
  for (float& v : scene.log_scales) v = -3.5f + 2.5f * unit(rng);
  for (float& v : scene.rotations) v = normal(rng);
  for (float& v : scene.opacity_logits) v = 4.0f * unit(rng);
  const int k_count = scene.sh_coefficients();
  for (size_t i = 0; i < scene.sh.size(); ++i) {
    scene.sh[i] = (i % k_count == 0) ? 1.5f * unit(rng) : 0.4f * unit(rng);
  }
  return scene;
}

PlyLayout GraphdecoLayout(int sh_degree, const std::string& type) {
  PlyLayout layout;
  for (const char* name : {"x", "y", "z", "nx", "ny", "nz", "f_dc_0", "f_dc_1", "f_dc_2"}) {
    layout.vertex.push_back({type, name});
  }
  const int rest = 3 * ((sh_degree + 1) * (sh_degree + 1) - 1);
  for (int j = 0; j < rest; ++j) layout.vertex.push_back({type, fmt::format("f_rest_{}", j)});
  for (const char* name :
       {"opacity", "scale_0", "scale_1", "scale_2", "rot_0", "rot_1", "rot_2", "rot_3"}) {
    layout.vertex.push_back({type, name});
  }
  return layout;
}

PlyLayout SplatTransformLayout() {
  PlyLayout layout;
  for (const char* name : {"x",
                           "y",
                           "z",
                           "f_dc_0",
                           "f_dc_1",
                           "f_dc_2",
                           "opacity",
                           "rot_0",
                           "rot_1",
                           "rot_2",
                           "rot_3",
                           "scale_0",
                           "scale_1",
                           "scale_2"}) {
    layout.vertex.push_back({"float", name});
  }
  return layout;
}

PlyLayout Shuffled(PlyLayout layout, uint32_t seed) {
  std::mt19937 rng(seed);
  std::shuffle(layout.vertex.begin(), layout.vertex.end(), rng);
  return layout;
}

std::string MakePly(const GaussianScene& scene, const PlyLayout& layout, long long vertex_count) {
  const std::string eol = layout.crlf ? "\r\n" : "\n";
  std::string header = "ply" + eol + "format " + layout.format + " 1.0" + eol;
  for (const std::string& comment : layout.comments) header += "comment " + comment + eol;
  const auto add_element =
      [&](const std::string& name, size_t count, const std::vector<PlyProperty>& properties) {
        header += fmt::format("element {} {}", name, count) + eol;
        for (const PlyProperty& p : properties) header += PropertyLine(p) + eol;
      };
  for (const PlyExtraElement& e : layout.before) add_element(e.name, e.count, e.properties);
  add_element("vertex",
              vertex_count >= 0 ? static_cast<size_t>(vertex_count) : scene.size(),
              layout.vertex);
  for (const PlyExtraElement& e : layout.after) add_element(e.name, e.count, e.properties);
  header += "end_header" + eol;

  PlyWriter writer(layout.format);
  writer.out() = header;
  for (const PlyExtraElement& e : layout.before) {
    for (size_t r = 0; r < e.count; ++r) writer.Row(e.properties, r);
  }
  for (size_t i = 0; i < scene.size(); ++i) {
    for (const PlyProperty& p : layout.vertex) {
      if (p.is_list) {
        writer.Value(p.count_type, 2);
        writer.Value(p.type, 7);
        writer.Value(p.type, 8);
        continue;
      }
      bool known = false;
      const double value = SceneValue(scene, i, p.name, &known);
      writer.Value(p.type, value);
    }
    writer.EndRow();
  }
  for (const PlyExtraElement& e : layout.after) {
    for (size_t r = 0; r < e.count; ++r) writer.Row(e.properties, r);
  }
  return writer.out();
}

std::string EncodeSpz(const GaussianScene& scene, int version, bool to_spz_frame) {
  const float flip = to_spz_frame ? -1.0f : 1.0f;
  const size_t n = scene.size();
  const int degree = scene.sh_degree;
  const int k_count = scene.sh_coefficients();
  std::array<std::string, 6> streams;  // positions alphas colours scales rotations sh
  for (size_t i = 0; i < n; ++i) {
    for (int a = 0; a < 3; ++a) {
      const float sign = a == 0 ? 1.0f : flip;  // PLY frame -> right-up-back
      const auto fixed =
          static_cast<int32_t>(std::lround(sign * scene.positions[3 * i + a] * 4096.0));
      for (int b = 0; b < 3; ++b)
        streams[0].push_back(static_cast<char>((fixed >> (8 * b)) & 0xff));
    }
    const double opacity = 1.0 / (1.0 + std::exp(-static_cast<double>(scene.opacity_logits[i])));
    streams[1].push_back(static_cast<char>(ToByte(opacity * 255.0)));
    for (int c = 0; c < 3; ++c) {
      const float dc = scene.sh[(3 * i + c) * k_count];
      streams[2].push_back(static_cast<char>(ToByte(dc * 0.15 * 255.0 + 127.5)));
    }
    for (int a = 0; a < 3; ++a) {
      streams[3].push_back(static_cast<char>(ToByte((scene.log_scales[3 * i + a] + 10.0) * 16.0)));
    }
    // x y z w in the right-up-back frame, unit length.
    const float* r = &scene.rotations[4 * i];
    std::array<double, 4> q = {r[1], flip * r[2], flip * r[3], r[0]};
    const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    for (double& v : q) v /= norm;
    if (version >= 3) {
      int largest = 0;
      for (int k = 1; k < 4; ++k) {
        if (std::abs(q[k]) > std::abs(q[largest])) largest = k;
      }
      if (q[largest] < 0) {
        for (double& v : q) v = -v;
      }
      uint32_t bits = static_cast<uint32_t>(largest);
      for (int k = 0; k < 4; ++k) {
        if (k == largest) continue;
        const auto magnitude =
            static_cast<uint32_t>(std::lround(511.0 * std::abs(q[k]) / std::sqrt(0.5)));
        bits = bits << 10 | (q[k] < 0 ? 1u : 0u) << 9 | std::min(magnitude, 511u);
      }
      PutU32(&streams[4], bits);
    } else {
      const double sign = q[3] < 0 ? -1.0 : 1.0;
      for (int k = 0; k < 3; ++k) {
        streams[4].push_back(static_cast<char>(ToByte(sign * q[k] * 127.5 + 127.5)));
      }
    }
    for (int k = 1; k < k_count; ++k) {
      for (int c = 0; c < 3; ++c) {
        const float sign = to_spz_frame ? static_cast<float>(kShFlip[k]) : 1.0f;
        const float value = sign * scene.sh[(3 * i + c) * k_count + k];
        streams[5].push_back(static_cast<char>(ToByte(value * 128.0 + 128.0)));
      }
    }
  }
  std::string header;
  PutU32(&header, 0x5053474e);
  PutU32(&header, static_cast<uint32_t>(version));
  PutU32(&header, static_cast<uint32_t>(n));
  header.push_back(static_cast<char>(degree));
  header.push_back(12);  // fractional bits
  header.push_back(0);   // flags
  if (version < 4) {
    header.push_back(0);
    std::string payload = header;
    for (const std::string& s : streams) payload += s;
    return Gzip(payload);
  }
  std::vector<std::string> compressed;
  for (const std::string& s : streams) {
    if (!s.empty()) compressed.push_back(ZstdFrame(s));
  }
  header.push_back(static_cast<char>(compressed.size()));
  PutU32(&header, 32);  // table of contents right after the header
  header.append(12, '\0');
  size_t c = 0;
  for (const std::string& s : streams) {
    if (s.empty()) continue;
    PutU64(&header, compressed[c++].size());
    PutU64(&header, s.size());
  }
  for (const std::string& s : compressed) header += s;
  return header;
}

void ExpectScenesEqual(const GaussianScene& expected, const GaussianScene& actual) {
  ASSERT_EQ(expected.sh_degree, actual.sh_degree);
  ASSERT_EQ(expected.size(), actual.size());
  EXPECT_EQ(expected.positions, actual.positions);
  EXPECT_EQ(expected.log_scales, actual.log_scales);
  EXPECT_EQ(expected.rotations, actual.rotations);
  EXPECT_EQ(expected.opacity_logits, actual.opacity_logits);
  EXPECT_EQ(expected.sh, actual.sh);
}

std::filesystem::path SharedData() {
  const std::filesystem::path path = POSECOMPASS_SHARED_DATA;
  std::error_code ec;
  return std::filesystem::is_directory(path, ec) ? path : std::filesystem::path();
}

}  // namespace posecompass::testing
