// The fuzz targets' seed corpus: valid files of every format the targets read,
// made with the project's own writers and generators, each checked to parse
// with the entry point its target calls. They are written under
// $POSECOMPASS_FUZZ_SEEDS/<target>/ (a temporary folder when it is unset), with
// a libFuzzer dictionary <target>.dict beside the folders for some targets.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <zlib.h>

#include <array>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "posecompass/io/colmap_points.h"
#include "posecompass/io/colmap_test_util.h"
#include "posecompass/io/dataset.h"
#include "posecompass/io/pose_table.h"
#include "posecompass/io/readers.h"
#include "posecompass/pipeline/run_config.h"
#include "posecompass/pipeline/synthetic_dataset.h"
#include "posecompass/ranking/score_table.h"
#include "posecompass/scene/scene_io.h"
#include "posecompass/scene/scene_test_util.h"
#include "posecompass/synth/trajectory.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/numbers.h"
#include "posecompass/util/temp_folder.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

fs::path SeedsFolder() {
  static const fs::path folder = [] {
    const char* env = std::getenv("POSECOMPASS_FUZZ_SEEDS");
    if (env != nullptr && *env != '\0') return fs::path(env);
    static const TempFolder temp("fuzz_seeds");
    return temp.path();
  }();
  return folder;
}

// Writes seed `name` of `target` (the fuzzer's name without "_fuzzer").
void WriteSeed(const std::string& target, const std::string& name, const std::string& bytes) {
  CreateDirectories(SeedsFolder() / target);
  WriteFileAtomic(SeedsFolder() / target / name, bytes);
}

// Writes a libFuzzer dictionary: one quoted token a line, non-printing bytes as \xNN.
void WriteDictionary(const std::string& target, const std::set<std::string>& tokens) {
  std::string text;
  for (const std::string& token : tokens) {
    text += '"';
    for (const char c : token) {
      const auto byte = static_cast<unsigned char>(c);
      if (byte < 0x20 || byte >= 0x7f || c == '"' || c == '\\') {
        text += fmt::format("\\x{:02x}", byte);
      } else {
        text += c;
      }
    }
    text += "\"\n";
  }
  WriteFileAtomic(SeedsFolder() / (target + ".dict"), text);
}

// Dictionary tokens: `list` split at '|', and `more`.
std::set<std::string> Tokens(std::string_view list, const std::set<std::string>& more = {}) {
  std::set<std::string> tokens = more;
  for (const std::string_view token : SplitFields(list, '|')) tokens.emplace(token);
  return tokens;
}

std::vector<Pose> Trajectory(size_t frames, uint64_t seed) {
  TrajectoryOptions options;
  options.frames = frames;
  options.seed = seed;
  return GenerateHandheldTrajectory(options);
}

std::string Numbers(const std::vector<double>& values, const char* separator = " ") {
  std::string text;
  for (size_t i = 0; i < values.size(); ++i) {
    if (i > 0) text += separator;
    text += FormatDouble(values[i]);
  }
  return text;
}

// The generated 7-Scenes dataset of the pipeline tests, made once.
const SyntheticDatasetFiles& SyntheticFiles() {
  static const SyntheticDatasetFiles files = [] {
    SyntheticDatasetOptions options;
    options.train_frames = 3;
    options.test_frames = 2;
    options.width = 16;
    options.height = 12;
    options.spacing = 1.0;
    static const TempFolder temp("fuzz_seeds_dataset");
    return WriteSyntheticSevenScenes(temp.path(), options);
  }();
  return files;
}

TEST(FuzzSeeds, PoseCsv) {
  const std::string predictions = ReadTextFile(SyntheticFiles().train_predictions);
  PoseTable table;
  table.extra_columns = {"image", "source"};
  const std::vector<Pose> poses = Trajectory(4, 1);
  for (size_t i = 0; i < poses.size(); ++i) {
    table.Add(fmt::format("frame {}.png", i), poses[i], {fmt::format("renders/{}.png", i), "a"});
  }
  for (const auto& [name, text] : {std::pair{"predictions.csv", predictions},
                                   {"extra_columns.csv", FormatPoseTable(table)},
                                   {"header_only.csv", FormatPoseTable(PoseTable{})}}) {
    EXPECT_NO_THROW(ParsePoseTable(text, name)) << name;
    WriteSeed("pose_csv", name, text);
  }
}

TEST(FuzzSeeds, ScoreTable) {
  ScoreTable scores;
  const std::vector<Pose> poses = Trajectory(5, 2);
  for (size_t i = 0; i < poses.size(); ++i) {
    scores.names.push_back(fmt::format("cand-{}-0", i));
    scores.poses.push_back(poses[i]);
    scores.sources.push_back(fmt::format("seq-01/frame-{:06d}.color.png", i));
    scores.raw[kDifficulty].push_back(0.1 * static_cast<double>(i));
    scores.raw[kNovelty].push_back(1.0 / static_cast<double>(i + 1));
    scores.raw[kObservability].push_back(std::nullopt);
  }
  NormalizeScores(&scores);
  ScoreTable selected = scores.Subset({3, 1});
  selected.rank = {0, 1};
  for (const auto& [name, table] : {std::pair{"scores.csv", scores}, {"selected.csv", selected}}) {
    const std::string text = FormatScoreTable(table);
    EXPECT_NO_THROW(ParseScoreTable(text, name)) << name;
    WriteSeed("score_table", name, text);
  }
}

TEST(FuzzSeeds, SevenScenes) {
  const fs::path dataset = SyntheticFiles().dataset;
  const std::string pose = ReadTextFile(dataset / "seq-01" / "frame-000000.pose.txt");
  EXPECT_NO_THROW(internal::ParseSevenScenesPose(pose, "frame-000000.pose.txt"));
  WriteSeed("seven_scenes", "frame-000000.pose.txt", pose);
  // 7-Scenes' own pose files end their lines in tabs.
  std::string tabbed;
  for (const char c : PoseMatrixText(Trajectory(2, 3)[0])) {
    tabbed += c == '\n' ? "\t\n" : std::string(1, c);
  }
  EXPECT_NO_THROW(internal::ParseSevenScenesPose(tabbed, "tabbed.pose.txt"));
  WriteSeed("seven_scenes", "tabbed.pose.txt", tabbed);
  const std::string split = ReadTextFile(dataset / "TrainSplit.txt") + "sequence12\r\n\n";
  std::vector<std::string> folders;
  internal::ForEachSevenScenesSequence(
      split, "TrainSplit.txt", [&](const std::string& folder, const std::string&) {
        folders.push_back(folder);
      });
  EXPECT_EQ(folders, (std::vector<std::string>{"seq-01", "seq-12"}));
  WriteSeed("seven_scenes", "TrainSplit.txt", split);
}

TEST(FuzzSeeds, Cambridge) {
  std::string text = "Visual Landmark Dataset V1\nImageFile, Camera Position [X Y Z W P Q R]\n\n";
  const std::vector<Pose> poses = Trajectory(3, 4);
  for (size_t i = 0; i < poses.size(); ++i) {
    const Eigen::Quaterniond q = poses[i].rotation.conjugate();  // world-to-camera on disk
    const Eigen::Vector3d& t = poses[i].translation;
    text += fmt::format("seq{}/frame{:05d}.png {}\n",
                        i % 2 + 1,
                        i,
                        Numbers({t.x(), t.y(), t.z(), q.w(), q.x(), q.y(), q.z()}));
  }
  EXPECT_EQ(internal::ParseCambridgeFrames(text, "dataset_train.txt", "root").size(), 3u);
  WriteSeed("cambridge", "dataset_train.txt", text);
}

TEST(FuzzSeeds, Colmap) {
  const std::string cameras =
      "# Camera list with one line of data per camera:\n"
      "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n"
      "1 PINHOLE 640 480 500 501 320 240\n"
      "2 SIMPLE_RADIAL 320 240 250 160 120 0.01\n"
      "3 OPENCV 64 48 50 50 32 24 0.1 -0.01 0.001 0.002\n";
  std::string images =
      "# Image list with two lines of data per image:\n"
      "#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n"
      "#   POINTS2D[] as (X, Y, POINT3D_ID)\n";
  const std::vector<Pose> poses = Trajectory(3, 5);
  for (size_t i = 0; i < poses.size(); ++i) {
    const Pose cam_from_world = poses[i].Inverse();
    const Eigen::Quaterniond& q = cam_from_world.rotation;
    const Eigen::Vector3d& t = cam_from_world.translation;
    images += fmt::format("{} {} {} image {}.jpg\n",
                          i + 1,
                          Numbers({q.w(), q.x(), q.y(), q.z(), t.x(), t.y(), t.z()}),
                          i + 1,
                          i);
    images += i == 1 ? "\n" : "10.5 20.25 -1 30 40 7\n";
  }
  const auto parsed = internal::ParseColmapCameras(cameras, "cameras.txt");
  EXPECT_EQ(parsed.size(), 3u);
  Dataset dataset;
  internal::ParseColmapImages(images, "images.txt", parsed, "images", &dataset);
  ASSERT_EQ(dataset.frames.size(), 3u);
  EXPECT_EQ(dataset.frames[0].name, "image 0.jpg");
  // The target reads cameras.txt, a NUL byte, then images.txt.
  WriteSeed("colmap", "model.txt", cameras + std::string(1, '\0') + images);
  WriteDictionary("colmap",
                  Tokens("PINHOLE|SIMPLE_PINHOLE|SIMPLE_RADIAL|RADIAL|OPENCV|FULL_OPENCV|"
                         "OPENCV_FISHEYE|SIMPLE_RADIAL_FISHEYE|RADIAL_FISHEYE|\n#",
                         {std::string(1, '\0')}));
}

TEST(FuzzSeeds, ColmapBinary) {
  // The target reads a uint32 length and cameras.bin, a uint32 length and
  // images.bin, then points3D.bin.
  const auto part = [](const std::string& bytes) {
    std::string out;
    for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((bytes.size() >> (8 * i)) & 0xff));
    return out + bytes;
  };
  for (const int images : {1, 3, 9}) {
    testing::ColmapModelRecords model = testing::SmallColmapModel(images);
    if (images == 1) model.points.resize(1);
    const std::string cameras = testing::ColmapCamerasBinary(model.cameras);
    const std::string image_bytes = testing::ColmapImagesBinary(model.images);
    const std::string points = testing::ColmapPointsBinary(model.points);
    const auto parsed = internal::ParseColmapCamerasBinary(cameras, "cameras.bin");
    EXPECT_EQ(parsed.size(), 2u);
    Dataset dataset;
    internal::ParseColmapImagesBinary(image_bytes, "images.bin", parsed, "images", &dataset);
    ASSERT_EQ(dataset.frames.size(), static_cast<size_t>(images));
    EXPECT_EQ(ParseColmapPointsBinary(points, "points3D.bin").size(), model.points.size());
    WriteSeed("colmap_binary",
              fmt::format("model_{}.bin", images),
              part(cameras) + part(image_bytes) + points);
  }
}

TEST(FuzzSeeds, Nerf) {
  const std::vector<Pose> poses = Trajectory(3, 6);
  const auto frames = [&](bool with_intrinsics) {
    Json list = Json::array();
    for (size_t i = 0; i < poses.size(); ++i) {
      Eigen::Matrix4d matrix = poses[i].ToMatrix();
      matrix.col(1) *= -1.0;  // OpenCV -> OpenGL axes
      matrix.col(2) *= -1.0;
      Json rows = Json::array();
      for (int r = 0; r < 4; ++r) {
        rows.push_back({matrix(r, 0), matrix(r, 1), matrix(r, 2), matrix(r, 3)});
      }
      Json frame = {{"file_path", fmt::format("./images/frame_{:05d}", i)},
                    {"transform_matrix", rows}};
      if (with_intrinsics) {
        frame.update({{"w", 64}, {"h", 48}, {"fl_x", 50.5}, {"fl_y", 50.0}, {"cx", 32}});
      }
      list.push_back(frame);
    }
    return list;
  };
  const Json blender = {
      {"camera_angle_x", 0.69}, {"frames", frames(false)}, {"w", 800}, {"h", 800}};
  const Json nerfstudio = {{"frames", frames(true)}, {"k1", 0.01}, {"camera_model", "OPENCV"}};
  for (const auto& [name, json] :
       {std::pair{"transforms.json", blender}, {"transforms_train.json", nerfstudio}}) {
    Dataset dataset;
    internal::ParseTransformsJson(json.dump(1), fs::path("root") / name, &dataset);
    EXPECT_EQ(dataset.frames.size(), 3u);
    EXPECT_TRUE(dataset.intrinsics.has_value());
    WriteSeed("nerf", name, json.dump(1));
  }
  WriteDictionary("nerf",
                  Tokens(R"("frames"|"file_path"|"transform_matrix"|"w"|"h"|"fl_x"|"fl_y"|)"
                         R"("cx"|"cy"|"camera_angle_x"|"camera_angle_y"|[|]|{|}|1e308|-0.0|null)"));
}

TEST(FuzzSeeds, CameraJson) {
  const std::string text = ReadTextFile(SyntheticFiles().camera);
  EXPECT_NO_THROW(ParseCameraJson(text, "camera.json"));
  WriteSeed("camera_json", "camera.json", text);
  WriteDictionary("camera_json",
                  Tokens(R"("width"|"height"|"fx"|"fy"|"cx"|"cy"|1e10|-1|2147483648|null)"));
}

TEST(FuzzSeeds, Similarity) {
  Similarity similarity;
  similarity.scale = 2.5;
  similarity.rotation_translation = Trajectory(2, 7)[0];
  const Eigen::Matrix4d matrix = similarity.ToMatrix();
  std::string rows;
  std::string commas;
  for (int r = 0; r < 4; ++r) {
    const std::vector<double> row = {matrix(r, 0), matrix(r, 1), matrix(r, 2), matrix(r, 3)};
    rows += Numbers(row) + "\n";
    commas += Numbers(row, ", ") + (r < 3 ? ",\n" : "\n");
  }
  for (const auto& [name, text] : {std::pair{"rows.txt", rows}, {"commas.txt", commas}}) {
    EXPECT_NEAR(ParseSimilarity(text, name).scale, 2.5, 1e-9) << name;
    WriteSeed("similarity", name, text);
  }
}

TEST(FuzzSeeds, RunConfig) {
  // Relative paths (resolved against the config's folder), so the seeds are
  // the same bytes on every machine.
  RunConfig small;
  small.train = "dataset";
  small.predictions = "train_predictions.csv";
  RunConfig full = small;
  full.splat = "scene.ply";
  full.camera = "camera.json";
  full.candidates.max_translation = 0.3;
  full.score.diff_bandwidth = 0.5;
  full.select.strategies = AllStrategies();
  full.eval.predictions = {{"baseline", "test_predictions.csv"}};
  full.model.enabled = true;
  full.finetune.budgets = {0.5, 1.0};
  for (const auto& [name, config] : {std::pair{"small.json", small}, {"full.json", full}}) {
    const std::string text = RunConfigJson(config).dump(1);
    EXPECT_NO_THROW(ParseRunConfig(Json::parse(text), name)) << name;
    WriteSeed("run_config", name, text);
  }
  // Values each field refuses when it is read: too large for an int, negative
  // for the unsigned seed, fractional, past any double (the fuzzer expects
  // InputError for each).
  const TempFolder refused("run_config_seeds");
  const std::vector<std::pair<std::string, std::string>> out_of_range = {
      {"int_too_large.json", R"({"train": "dataset", "select": {"k": 4294967297}})"},
      {"seed_negative.json", R"({"train": "dataset", "seed": -1})"},
      {"knn_fractional.json", R"({"train": "dataset", "score": {"knn": 2.5}})"},
      {"overflow.json", R"({"train": "dataset", "score": {"gs_offset": 1e400}})"},
      {"seed_too_large.json", R"({"train": "dataset", "seed": 18446744073709551616})"}};
  for (const auto& [name, text] : out_of_range) {
    WriteFileAtomic(refused / name, text);
    EXPECT_THROW(ParseRunConfig(ReadRunConfigJson(refused / name), name), InputError) << name;
    WriteSeed("run_config", name, text);
  }
  std::set<std::string> tokens = {"table3",
                                  "indoor",
                                  "outdoor",
                                  "null",
                                  "true",
                                  "false",
                                  "-1",
                                  "2.5",
                                  "1e400",
                                  "4294967297",
                                  "18446744073709551616"};
  for (const ConfigField& field : RunConfigFields()) {
    for (const std::string_view part : SplitFields(field.key, '.')) {
      tokens.insert(fmt::format("\"{}\"", part));
    }
  }
  for (const Strategy strategy : AllStrategies()) {
    tokens.insert(fmt::format("\"{}\"", StrategyName(strategy)));
  }
  WriteDictionary("run_config", tokens);
}

// A .splat record (DESIGN §6): position, linear scale, RGBA, quaternion bytes.
std::string SplatRecord(const std::array<float, 6>& position_scale,
                        const std::array<uint8_t, 8>& rgba_rotation) {
  std::string record(32, '\0');
  std::memcpy(record.data(), position_scale.data(), 24);
  std::memcpy(record.data() + 24, rgba_rotation.data(), 8);
  return record;
}

TEST(FuzzSeeds, Splat) {
  const std::string splat =
      SplatRecord({0.5f, -1, 2, 0.01f, 0.02f, 0.5f}, {200, 60, 128, 255, 255, 128, 128, 128}) +
      SplatRecord({1, 1, 1, 1, 1, 1}, {0, 0, 0, 0, 192, 64, 128, 100});
  SceneReadSummary summary;
  ReadSplatFromMemory(splat, "two.splat", {}, &summary);
  EXPECT_EQ(summary.gaussians, 2u);
  WriteSeed("splat", "two.splat", splat);
}

// The content of a gzip stream.
std::string Gunzip(const std::string& gzip) {
  z_stream stream{};
  EXPECT_EQ(inflateInit2(&stream, 15 + 16), Z_OK);
  stream.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(gzip.data()));
  stream.avail_in = static_cast<uInt>(gzip.size());
  std::string out;
  int status = Z_OK;
  while (status == Z_OK) {
    char buffer[4096];
    stream.next_out = reinterpret_cast<Bytef*>(buffer);
    stream.avail_out = sizeof(buffer);
    status = inflate(&stream, Z_NO_FLUSH);
    out.append(buffer, sizeof(buffer) - stream.avail_out);
  }
  EXPECT_EQ(status, Z_STREAM_END);
  inflateEnd(&stream);
  return out;
}

TEST(FuzzSeeds, Spz) {
  for (const int version : {2, 3, 4}) {
    const std::string spz = testing::EncodeSpz(testing::RandomScene(2, 1, 10 + version), version);
    SceneReadSummary summary;
    ReadSpzFromMemory(spz, "two.spz", {}, &summary);
    EXPECT_EQ(summary.gaussians, 2u);
    WriteSeed("spz", fmt::format("v{}.spz", version), spz);
    // The target also reads an input without magic as the content of a gzip
    // stream (versions 2 and 3).
    if (version < 4) WriteSeed("spz", fmt::format("v{}_content.bin", version), Gunzip(spz));
  }
  WriteDictionary("spz", {"NGSP", "\x1f\x8b", std::string("\x02\x00\x00\x00", 4)});
}

TEST(FuzzSeeds, Ply) {
  using testing::PlyLayout;
  const GaussianScene scene = testing::RandomScene(2, 1, 20);
  PlyLayout ascii = testing::Shuffled(testing::GraphdecoLayout(1), 3);
  ascii.format = "ascii";
  ascii.comments = {"seed"};
  PlyLayout big_endian = testing::GraphdecoLayout(0, "double");
  big_endian.format = "binary_big_endian";
  big_endian.crlf = true;
  PlyLayout elements = testing::SplatTransformLayout();
  elements.before = {{"camera", 1, {{"uchar", "id"}}}};
  elements.after = {{"face", 1, {{"int", "vertex_indices", true}}}};
  const std::vector<std::pair<std::string, std::string>> seeds = {
      {"graphdeco.ply", EncodePly(scene)},
      {"ascii.ply", testing::MakePly(scene, ascii)},
      {"big_endian.ply", testing::MakePly(scene, big_endian)},
      {"elements.ply", testing::MakePly(scene, elements)},
  };
  for (const auto& [name, bytes] : seeds) {
    SceneReadSummary summary;
    ReadPlyFromMemory(bytes, name, {}, &summary);
    EXPECT_EQ(summary.gaussians, 2u) << name;
    WriteSeed("ply", name, bytes);
  }
  WriteDictionary("ply",
                  Tokens("ply\n|format |ascii|binary_little_endian|binary_big_endian| 1.0\n|"
                         "element |vertex|face|property |list |char |uchar |short |ushort |int |"
                         "uint |float |double |float32 |float64 |f_dc_0|f_rest_0|f_rest_44|"
                         "opacity|scale_0|rot_0|comment |end_header\n|nan|inf|-inf"));
}

}  // namespace
}  // namespace posecompass
