// The PLY reader on broken and hostile files: one clear InputError naming the
// file and the vertex or header line, never a crash.
#include <gtest/gtest.h>

#include <limits>
#include <string>

#include "posecompass/scene/scene_io.h"
#include "posecompass/scene/scene_test_util.h"
#include "posecompass/util/error.h"

namespace posecompass {
namespace {

using testing::GraphdecoLayout;
using testing::MakePly;
using testing::PlyLayout;
using testing::RandomScene;

// The message of the InputError that reading `bytes` throws ("" if none).
std::string PlyErrorOf(const std::string& bytes, const SceneReadOptions& options = {}) {
  try {
    ReadPlyFromMemory(bytes, "bad.ply", options);
  } catch (const InputError& error) {
    return error.what();
  }
  return "";
}

#define EXPECT_ERROR_HAS(bytes, text)                                           \
  do {                                                                          \
    const std::string message = PlyErrorOf(bytes);                              \
    EXPECT_NE(message.find("bad.ply"), std::string::npos) << message;           \
    EXPECT_NE(message.find(text), std::string::npos) << "message: " << message; \
  } while (false)

std::string Header(const std::string& properties, const std::string& format = "ascii") {
  return "ply\nformat " + format + " 1.0\nelement vertex 1\n" + properties + "end_header\n";
}

const char* const kRequired =
    "property float x\nproperty float y\nproperty float z\nproperty float f_dc_0\n"
    "property float f_dc_1\nproperty float f_dc_2\nproperty float opacity\n"
    "property float scale_0\nproperty float scale_1\nproperty float scale_2\n"
    "property float rot_0\nproperty float rot_1\nproperty float rot_2\nproperty float rot_3\n";
const char* const kRow = "0 0 0 0 0 0 0 0 0 0 1 0 0 0\n";

TEST(PlyErrors, MissingRequiredPropertyIsNamed) {
  for (const char* name : {"x", "f_dc_2", "opacity", "scale_1", "rot_3"}) {
    PlyLayout layout = GraphdecoLayout(0);
    std::erase_if(layout.vertex, [&](const testing::PlyProperty& p) { return p.name == name; });
    EXPECT_ERROR_HAS(MakePly(RandomScene(2, 0, 1), layout), std::string("'") + name + "'");
  }
}

TEST(PlyErrors, CompressedPlyGetsAHint) {
  EXPECT_ERROR_HAS(Header("property uint packed_position\n"), "compressed PLY");
}

TEST(PlyErrors, WrongTypeNamesTheHeaderLine) {
  const std::string bytes =
      "ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty uchar x\n";
  EXPECT_ERROR_HAS(bytes + "end_header\n", "bad.ply:4: property 'x' has type uchar");
  PlyLayout layout = GraphdecoLayout(1);
  layout.vertex[12].type = "int";  // f_rest_3
  EXPECT_ERROR_HAS(MakePly(RandomScene(1, 1, 1), layout), "bad.ply:16: property 'f_rest_3'");
  EXPECT_ERROR_HAS(Header(std::string(kRequired) + "property list uchar float f_rest_0\n"),
                   "is a list");
}

TEST(PlyErrors, BadRestCounts) {
  PlyLayout layout = GraphdecoLayout(1);
  layout.vertex.erase(layout.vertex.begin() + 10);  // f_rest_1 gone: 8 left
  EXPECT_ERROR_HAS(MakePly(RandomScene(1, 1, 1), layout), "8 f_rest properties");
  layout.vertex.push_back({"float", "f_rest_20"});  // 9, but f_rest_1 missing
  EXPECT_ERROR_HAS(MakePly(RandomScene(1, 1, 1), layout), "f_rest_1 is missing");
}

TEST(PlyErrors, MalformedHeaders) {
  EXPECT_ERROR_HAS("", "not a PLY file");
  EXPECT_ERROR_HAS("plx\n", "not a PLY file");
  EXPECT_ERROR_HAS("ply\nformat ascii 1.0\nelement vertex 1\n", "no end_header");
  EXPECT_ERROR_HAS("ply\nformat ascii 1.0\nelement vertex 1\nend_hea", "no end_header");
  EXPECT_ERROR_HAS("ply\nformat binary_middle_endian 1.0\nend_header\n", "bad.ply:2:");
  EXPECT_ERROR_HAS("ply\nformat ascii 2.0\nend_header\n", "unknown PLY version");
  EXPECT_ERROR_HAS("ply\nelement vertex 1\nend_header\n", "no format line");
  EXPECT_ERROR_HAS("ply\nformat ascii 1.0\nformat ascii 1.0\n", "bad.ply:3: a second format");
  EXPECT_ERROR_HAS("ply\nformat ascii 1.0\nproperty float x\n", "bad.ply:3: property before");
  EXPECT_ERROR_HAS("ply\nformat ascii 1.0\nelement vertex -1\n", "bad.ply:3: element count");
  EXPECT_ERROR_HAS("ply\nformat ascii 1.0\nelement vertex 99999999999999999999999\n",
                   "element count");
  EXPECT_ERROR_HAS("ply\nformat ascii 1.0\nelement vertex 1\nproperty half x\n",
                   "bad.ply:4: unknown PLY type 'half'");
  EXPECT_ERROR_HAS("ply\nformat ascii 1.0\nelement vertex 1\nproperty list float int x\n",
                   "integer type");
  EXPECT_ERROR_HAS("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float x\n",
                   "bad.ply:5: property 'x' appears twice");
  EXPECT_ERROR_HAS("ply\nformat ascii 1.0\nelement vertex 1\nelement vertex 2\n",
                   "bad.ply:4: element 'vertex' appears twice");
  EXPECT_ERROR_HAS("ply\nformat ascii 1.0\nbanana\n", "bad.ply:3: unknown PLY header keyword");
  EXPECT_ERROR_HAS("ply\nformat ascii 1.0\nelement face 0\nend_header\n", "no 'element vertex'");
  EXPECT_ERROR_HAS("ply\nformat ascii 1.0\nend_header extra\n", "after end_header");
}

TEST(PlyErrors, TruncatedBinaryAtEveryOffsetNamesTheFile) {
  PlyLayout layout = GraphdecoLayout(1);
  layout.after.push_back({"face", 3, {{"int", "vertex_indices", true, "uchar"}}});
  const std::string full = MakePly(RandomScene(4, 1, 2), layout);
  const size_t header_end = full.find("end_header\n") + 11;
  for (size_t size = 0; size < full.size(); ++size) {
    const std::string message = PlyErrorOf(full.substr(0, size));
    ASSERT_NE(message.find("bad.ply"), std::string::npos) << "size " << size << ": " << message;
    constexpr size_t kStride = 26 * 4;  // 26 floats a vertex at SH degree 1
    if (size >= header_end && size < header_end + 4 * kStride) {
      const size_t vertex = (size - header_end) / kStride;
      EXPECT_NE(message.find("vertex " + std::to_string(vertex) + " of 4"), std::string::npos)
          << message;
    }
  }
}

TEST(PlyErrors, TruncatedAsciiAtEveryOffsetNeverCrashes) {
  PlyLayout layout = GraphdecoLayout(0);
  layout.format = "ascii";
  layout.after.push_back({"face", 2, {{"int", "vertex_indices", true, "uchar"}}});
  const std::string full = MakePly(RandomScene(3, 0, 3), layout);
  size_t failures = 0;
  for (size_t size = 0; size < full.size(); ++size) {
    try {
      ReadPlyFromMemory(full.substr(0, size), "bad.ply");
    } catch (const InputError& error) {
      ++failures;
      ASSERT_NE(std::string(error.what()).find("bad.ply"), std::string::npos) << error.what();
    }
  }
  // Only cuts inside the last token of a number can still parse.
  EXPECT_GT(failures, full.size() * 9 / 10);
}

TEST(PlyErrors, CountThatIsTooLargeNamesTheMissingVertex) {
  const GaussianScene scene = RandomScene(5, 0, 4);
  EXPECT_ERROR_HAS(MakePly(scene, GraphdecoLayout(0), 7), "vertex 5 of 7");
  PlyLayout ascii = GraphdecoLayout(0);
  ascii.format = "ascii";
  EXPECT_ERROR_HAS(MakePly(scene, ascii, 7), "vertex 5 of 7 is missing");
}

TEST(PlyErrors, HugeCountsFailFastWithoutAllocating) {
  const std::string huge = "element vertex 18446744073709551615\n";
  for (const char* format : {"binary_little_endian", "ascii"}) {
    std::string bytes =
        "ply\nformat " + std::string(format) + " 1.0\n" + huge + kRequired + "end_header\n" + kRow;
    EXPECT_ERROR_HAS(bytes, "ends early");
  }
  std::string lists =
      "ply\nformat binary_little_endian 1.0\nelement face 2\n"
      "property list uint int idx\nelement vertex 0\n" +
      std::string(kRequired) + "end_header\n";
  lists += std::string("\xff\xff\xff\xff", 4);
  EXPECT_ERROR_HAS(lists, "element 'face' row 0 of 2");
  std::string negative =
      "ply\nformat binary_little_endian 1.0\nelement face 1\n"
      "property list int int idx\nelement vertex 0\n" +
      std::string(kRequired) + "end_header\n";
  negative += std::string("\xff\xff\xff\xff", 4);
  EXPECT_ERROR_HAS(negative, "negative length");
}

TEST(PlyErrors, CountThatIsTooSmallIsAnError) {
  const GaussianScene scene = RandomScene(5, 0, 5);
  EXPECT_ERROR_HAS(MakePly(scene, GraphdecoLayout(0), 3), "header's 3");
  PlyLayout ascii = GraphdecoLayout(0);
  ascii.format = "ascii";
  EXPECT_ERROR_HAS(MakePly(scene, ascii, 3), "data after the last element");
}

TEST(PlyErrors, StrayTrailingBytesOnlyWarn) {
  const GaussianScene scene = RandomScene(2, 0, 6);
  SceneReadSummary summary;
  const GaussianScene read =
      ReadPlyFromMemory(MakePly(scene, GraphdecoLayout(0)) + "\n\n\n", "ok.ply", {}, &summary);
  EXPECT_EQ(read.size(), 2u);
  ASSERT_EQ(summary.warnings.size(), 1u);
  EXPECT_NE(summary.warnings[0].find("3 stray bytes"), std::string::npos);
}

TEST(PlyErrors, NanAnywhereAndInfOutsideOpacityNameVertexAndProperty) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  struct Case {
    float value;
    size_t array;  // 0 positions, 1 scales, 2 rotations, 3 opacity, 4 sh
    size_t index;
    std::string expected;
  };
  const std::vector<Case> cases = {
      {nan, 0, 3 * 2 + 0, "vertex 2: x is nan"},
      {inf, 0, 3 * 1 + 2, "vertex 1: z is inf"},
      {-inf, 1, 3 * 3 + 1, "vertex 3: scale_1 is -inf"},
      {nan, 2, 4 * 0 + 3, "vertex 0: rot_3 is nan"},
      {nan, 3, 2, "vertex 2: opacity is nan"},
      {inf, 4, (3 * 1 + 0) * 4 + 0, "vertex 1: f_dc_0 is inf"},
      {nan, 4, (3 * 2 + 2) * 4 + 1, "vertex 2: f_rest_6 is nan"},
      {-inf, 4, (3 * 3 + 1) * 4 + 3, "vertex 3: f_rest_5 is -inf"},
  };
  for (const Case& c : cases) {
    GaussianScene scene = RandomScene(4, 1, 7);
    std::vector<float>* arrays[] = {
        &scene.positions, &scene.log_scales, &scene.rotations, &scene.opacity_logits, &scene.sh};
    (*arrays[c.array])[c.index] = c.value;
    for (const char* format : {"binary_little_endian", "ascii"}) {
      PlyLayout layout = GraphdecoLayout(1);
      layout.format = format;
      EXPECT_ERROR_HAS(MakePly(scene, layout), c.expected);
    }
  }
}

TEST(PlyErrors, ZeroRotationIsInvalid) {
  GaussianScene scene = RandomScene(3, 0, 8);
  std::fill_n(scene.rotations.begin() + 4, 4, 0.0f);
  EXPECT_ERROR_HAS(MakePly(scene, GraphdecoLayout(0)), "vertex 1: rotation rot_0..3 has zero");
}

TEST(PlyErrors, DoubleBeyondFloatRangeIsInf) {
  const std::string bytes = Header(kRequired) + "1e300 0 0 0 0 0 0 0 0 0 1 0 0 0\n";
  std::string doubles = bytes;
  for (size_t at = doubles.find("float"); at != std::string::npos; at = doubles.find("float", at)) {
    doubles.replace(at, 5, "double");
  }
  EXPECT_ERROR_HAS(doubles, "vertex 0: x is inf");
  EXPECT_ERROR_HAS(bytes, "'1e300' is not a float value for property 'x'");
}

TEST(PlyErrors, AsciiRowProblemsNameTheLine) {
  const std::string header = Header(kRequired);
  const std::string line = "bad.ply:" + std::to_string(19) + ": vertex 0";
  EXPECT_ERROR_HAS(header + "0 0 0 0 0 0 0 0 0 0 1 0 0\n", line + ": the line ends before");
  EXPECT_ERROR_HAS(header + "0 0 0 0 0 0 0 0 0 0 1 0 0 0 5\n", line + ": more values");
  EXPECT_ERROR_HAS(header + "0 0 zero 0 0 0 0 0 0 0 1 0 0 0\n", "'zero' is not a float");
  EXPECT_ERROR_HAS(header + "0 0 0x1 0 0 0 0 0 0 0 1 0 0 0\n", "'0x1'");
  const std::string with_list = Header(std::string(kRequired) + "property list uchar int ids\n");
  EXPECT_ERROR_HAS(with_list + "0 0 0 0 0 0 0 0 0 0 1 0 0 0 3 1 2\n", "fewer than its 3 items");
  EXPECT_ERROR_HAS(with_list + "0 0 0 0 0 0 0 0 0 0 1 0 0 0 -1\n", "list length '-1'");
}

TEST(PlyErrors, DropInvalidDoesNotHideStructuralErrors) {
  SceneReadOptions options;
  options.drop_invalid = true;
  const std::string message =
      PlyErrorOf(MakePly(RandomScene(5, 0, 9), GraphdecoLayout(0), 7), options);
  EXPECT_NE(message.find("vertex 5 of 7"), std::string::npos) << message;
}

TEST(PlyErrors, UnknownFormatIsNamed) {
  try {
    ReadSceneFromMemory("GIF89a....", "picture.gif");
    FAIL() << "no error";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("picture.gif: unknown scene format"),
              std::string::npos);
  }
  EXPECT_THROW(ReadSceneFromMemory("GIF89a....", "picture.ply"), InputError);
  EXPECT_THROW(ReadSceneFromMemory("GIF89a....", "picture.spz"), InputError);
  EXPECT_THROW(ReadScene("/no/such/file.ply"), InputError);
  EXPECT_THROW(ReadScene(std::filesystem::temp_directory_path()), InputError);
}

}  // namespace
}  // namespace posecompass
