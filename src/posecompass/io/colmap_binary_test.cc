// COLMAP binary models (cameras.bin, images.bin, points3D.bin) against the
// text models of the same content, their errors, and where both find the
// images from a relative path.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "posecompass/io/colmap_points.h"
#include "posecompass/io/colmap_test_util.h"
#include "posecompass/io/dataset.h"
#include "posecompass/io/readers.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/temp_folder.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;
using testing::ColmapModelRecords;

const fs::path kRoom = fs::path(POSECOMPASS_SHARED_DATA) / "captures" / "room";

// The fields in which two readings of a model differ, e.g. "frame 3 (a.jpg)
// tx"; empty when every value is the same double.
std::vector<std::string> Differences(const Dataset& a, const Dataset& b) {
  std::vector<std::string> out;
  if (a.frames.size() != b.frames.size()) return {"frame count"};
  for (size_t i = 0; i < a.frames.size(); ++i) {
    const Frame& fa = a.frames[i];
    const Frame& fb = b.frames[i];
    const std::string at = fmt::format("frame {} ({})", i, fa.name);
    if (fa.name != fb.name) out.push_back(at + " name");
    if (fa.image_path != fb.image_path) out.push_back(at + " image_path");
    const Pose& pa = fa.world_from_cam;
    const Pose& pb = fb.world_from_cam;
    for (int k = 0; k < 4; ++k) {
      if (pa.rotation.coeffs()[k] != pb.rotation.coeffs()[k]) out.push_back(at + " rotation");
    }
    for (int k = 0; k < 3; ++k) {
      if (pa.translation[k] != pb.translation[k]) out.push_back(at + " translation");
    }
  }
  if (a.intrinsics.has_value() != b.intrinsics.has_value()) {
    out.push_back("intrinsics");
  } else if (a.intrinsics) {
    const Intrinsics& ia = *a.intrinsics;
    const Intrinsics& ib = *b.intrinsics;
    if (ia.fx != ib.fx || ia.fy != ib.fy || ia.cx != ib.cx || ia.cy != ib.cy ||
        ia.width != ib.width || ia.height != ib.height) {
      out.push_back("intrinsics");
    }
  }
  if (a.distortion.has_value() != b.distortion.has_value()) {
    out.push_back("distortion");
  } else if (a.distortion) {
    const Distortion& da = *a.distortion;
    const Distortion& db = *b.distortion;
    if (da.k1 != db.k1 || da.k2 != db.k2 || da.p1 != db.p1 || da.p2 != db.p2 || da.k3 != db.k3) {
      out.push_back("distortion");
    }
  }
  if (a.unmodelled_distortion != b.unmodelled_distortion) out.push_back("unmodelled_distortion");
  return out;
}

// The points as sorted (X Y Z R G B) rows: COLMAP writes them from a hash
// map, so the text and binary files of one model may hold them in two orders.
std::vector<std::array<double, 6>> SortedRows(const ColmapPoints& points) {
  std::vector<std::array<double, 6>> rows;
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d& p = points.positions[i];
    const Eigen::Vector3d& c = points.colors[i];
    rows.push_back({p.x(), p.y(), p.z(), c.x(), c.y(), c.z()});
  }
  std::sort(rows.begin(), rows.end());
  return rows;
}

std::vector<std::string> Differences(const ColmapPoints& a, const ColmapPoints& b) {
  if (a.size() != b.size()) return {"point count"};
  std::vector<std::string> out;
  for (size_t i = 0; i < a.size(); ++i) {
    if (a.positions[i] != b.positions[i]) out.push_back(fmt::format("point {} position", i));
    if (a.colors[i] != b.colors[i]) out.push_back(fmt::format("point {} colour", i));
  }
  return out;
}

// Umeyama's least-squares similarity to = scale * rotation * from + translation
// (written here: Eigen::umeyama draws a false -Warray-bounds from GCC 12).
struct SimilarityFit {
  double scale = 1;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
};
SimilarityFit FitSimilarity(const Eigen::Matrix3Xd& from, const Eigen::Matrix3Xd& to) {
  const double n = static_cast<double>(from.cols());
  const Eigen::Vector3d from_mean = from.rowwise().mean();
  const Eigen::Vector3d to_mean = to.rowwise().mean();
  const Eigen::Matrix3Xd a = from.colwise() - from_mean;  // [3, N]
  const Eigen::Matrix3Xd b = to.colwise() - to_mean;      // [3, N]
  const Eigen::Matrix3d covariance = b * a.transpose() / n;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(covariance,
                                              Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Vector3d signs = Eigen::Vector3d::Ones();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0) signs.z() = -1;
  SimilarityFit fit;
  fit.rotation = svd.matrixU() * signs.asDiagonal() * svd.matrixV().transpose();
  fit.scale = svd.singularValues().dot(signs) / (a.squaredNorm() / n);
  fit.translation = to_mean - fit.scale * fit.rotation * from_mean;
  return fit;
}

// Both splits of a dataset, train frames first.
Dataset BothSplits(const fs::path& path) {
  Dataset all = ReadDataset(path, {DatasetFormat::kAuto, Split::kTrain});
  const Dataset test = ReadDataset(path, {DatasetFormat::kAuto, Split::kTest});
  all.frames.insert(all.frames.end(), test.frames.begin(), test.frames.end());
  return all;
}

std::string ErrorOf(const std::function<void()>& read) {
  try {
    read();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

class ColmapBinaryTest : public ::testing::Test {
 protected:
  // The model as binary files in `folder` (under the temporary folder).
  void WriteBinary(const fs::path& folder, const ColmapModelRecords& model) {
    CreateDirectories(dir_ / folder);
    WriteFileAtomic(dir_ / folder / "cameras.bin", testing::ColmapCamerasBinary(model.cameras));
    WriteFileAtomic(dir_ / folder / "images.bin", testing::ColmapImagesBinary(model.images));
    WriteFileAtomic(dir_ / folder / "points3D.bin", testing::ColmapPointsBinary(model.points));
  }
  void WriteText(const fs::path& folder, const ColmapModelRecords& model) {
    CreateDirectories(dir_ / folder);
    WriteFileAtomic(dir_ / folder / "cameras.txt", testing::ColmapCamerasText(model.cameras));
    WriteFileAtomic(dir_ / folder / "images.txt", testing::ColmapImagesText(model.images));
    WriteFileAtomic(dir_ / folder / "points3D.txt", testing::ColmapPointsText(model.points));
  }
  std::string BinaryError(const ColmapModelRecords& model) {
    WriteBinary("bad", model);
    return ErrorOf([&] { ReadDataset(dir_ / "bad"); });
  }
  std::string TextError(const ColmapModelRecords& model) {
    WriteText("bad_text", model);
    return ErrorOf([&] { ReadDataset(dir_ / "bad_text"); });
  }

  TempFolder temp_{"colmap_binary"};
  fs::path dir_ = temp_.path();
};

TEST_F(ColmapBinaryTest, SmallModelGivesWhatItsTextGives) {
  const ColmapModelRecords model = testing::SmallColmapModel(11);
  WriteBinary("bin/sparse/0", model);
  WriteText("text/sparse/0", model);
  CreateDirectories(dir_ / "bin" / "images");
  for (const Split split : {Split::kTrain, Split::kTest}) {
    const Dataset binary = ReadDataset(dir_ / "bin", {DatasetFormat::kAuto, split});
    const Dataset text = ReadDataset(dir_ / "text", {DatasetFormat::kAuto, split});
    EXPECT_EQ(binary.format, DatasetFormat::kColmap);
    EXPECT_EQ(binary.root, dir_ / "bin" / "sparse" / "0");
    ASSERT_EQ(binary.frames.size(), split == Split::kTest ? 2u : 9u);
    // The image folders differ (bin/images, text/sparse/0/images): compare the names.
    Dataset text_here = text;
    for (Frame& frame : text_here.frames) frame.image_path = dir_ / "bin" / "images" / frame.name;
    EXPECT_EQ(Differences(binary, text_here), std::vector<std::string>{});
    EXPECT_EQ(text.frames[0].image_path,
              dir_ / "text" / "sparse" / "0" / "images" / text.frames[0].name);
  }
  // The first image's camera (id 3, OPENCV) is the dataset's.
  const Dataset binary = ReadDataset(dir_ / "bin");
  ASSERT_TRUE(binary.intrinsics && binary.distortion);
  EXPECT_EQ(binary.intrinsics->fx, 50.5);
  EXPECT_EQ(binary.intrinsics->cy, 23.5);
  EXPECT_EQ(binary.distortion->p2, -2e-4);
  EXPECT_EQ(binary.frames[0].name, "frame 001.jpg");
  const Eigen::Vector3d centre = binary.frames[0].world_from_cam.translation;
  EXPECT_NEAR(std::hypot(centre.x(), centre.z()), 3.0, 1e-12);

  const ColmapPoints points = ReadColmapSparsePoints(dir_ / "bin" / "sparse" / "0");
  EXPECT_EQ(points.file, dir_ / "bin" / "sparse" / "0" / "points3D.bin");
  ASSERT_EQ(points.size(), 5u);
  EXPECT_EQ(points.colors[2], Eigen::Vector3d(100, 255, 2));
  EXPECT_EQ(Differences(points, ReadColmapSparsePoints(dir_ / "text" / "sparse" / "0")),
            std::vector<std::string>{});
}

TEST_F(ColmapBinaryTest, DetectedLikeTheTextModel) {
  const ColmapModelRecords model = testing::SmallColmapModel(3);
  WriteBinary("a", model);
  WriteBinary("b/sparse/0", model);
  WriteBinary("c/sparse", model);
  for (const fs::path& path : {dir_ / "a",
                               dir_ / "b",
                               dir_ / "c",
                               dir_ / "a" / "images.bin",
                               dir_ / "a" / "cameras.bin"}) {
    EXPECT_EQ(DetectDatasetFormat(path), DatasetFormat::kColmap) << path;
    EXPECT_EQ(ReadDataset(path).frames.size(), 2u) << path;
  }
  // A folder with both reads the text model.
  ColmapModelRecords other = model;
  other.images[1].name = "from text.jpg";
  WriteText("a", other);
  EXPECT_EQ(ReadDataset(dir_ / "a").frames[0].name, "from text.jpg");
  EXPECT_EQ(ReadColmapSparsePoints(dir_ / "a").file, dir_ / "a" / "points3D.txt");
  // Without points3D.bin there are no points, and no error.
  fs::remove(dir_ / "b" / "sparse" / "0" / "points3D.bin");
  EXPECT_EQ(ReadColmapSparsePoints(dir_ / "b" / "sparse" / "0").size(), 0u);
}

TEST_F(ColmapBinaryTest, CamerasTruncatedAtEveryByteAreErrors) {
  const std::string bytes = testing::ColmapCamerasBinary(testing::SmallColmapModel(1).cameras);
  ASSERT_EQ(bytes.size(), 8u + (24 + 8 * 8) + (24 + 4 * 8));
  EXPECT_EQ(internal::ParseColmapCamerasBinary(bytes, "cameras.bin").size(), 2u);
  for (size_t size = 0; size < bytes.size(); ++size) {
    const std::string error =
        ErrorOf([&] { internal::ParseColmapCamerasBinary(bytes.substr(0, size), "cameras.bin"); });
    EXPECT_EQ(error.rfind("cameras.bin: ", 0), 0u) << size << ": " << error;
    EXPECT_NE(error.find("byte"), std::string::npos) << size << ": " << error;
  }
  EXPECT_EQ(ErrorOf([&] { internal::ParseColmapCamerasBinary(bytes.substr(0, 5), "cameras.bin"); }),
            "cameras.bin: truncated at byte 5: the header's count of cameras at byte 0 needs 8 "
            "bytes");
  EXPECT_EQ(
      ErrorOf([&] { internal::ParseColmapCamerasBinary(bytes.substr(0, 20), "cameras.bin"); }),
      "cameras.bin: the header counts 2 cameras, which need at least 24 bytes each, but only "
      "12 bytes follow it (the count disagrees with the file size)");
  EXPECT_EQ(
      ErrorOf([&] { internal::ParseColmapCamerasBinary(bytes.substr(0, 95), "cameras.bin"); }),
      "cameras.bin: truncated at byte 95: camera 1 of 2 PARAMS at byte 88 needs 8 bytes");
  // Through the reader, the error names the file's path.
  WriteBinary("cut", testing::SmallColmapModel(2));
  WriteFileAtomic(dir_ / "cut" / "cameras.bin", bytes.substr(0, 60));
  EXPECT_EQ(ErrorOf([&] { ReadDataset(dir_ / "cut"); }),
            (dir_ / "cut" / "cameras.bin").string() +
                ": truncated at byte 60: camera 1 of 2 PARAMS at byte 56 needs 8 bytes");
}

TEST_F(ColmapBinaryTest, CountsThatDisagreeWithTheSizeAreErrors) {
  const ColmapModelRecords model = testing::SmallColmapModel(3);
  std::string images = testing::ColmapImagesBinary(model.images);
  images[0] = 2;  // 2 of the 3 images: bytes are left over
  EXPECT_EQ(ErrorOf([&] {
              internal::ParseColmapImagesBinary(images, "images.bin", {}, "", nullptr);
            }).find("images.bin image 1 (IMAGE_ID 5, byte 8): CAMERA_ID 3 is not in cameras.bin"),
            0u);
  const auto cameras = internal::ParseColmapCamerasBinary(
      testing::ColmapCamerasBinary(model.cameras), "cameras.bin");
  Dataset dataset;
  const std::string error = ErrorOf(
      [&] { internal::ParseColmapImagesBinary(images, "images.bin", cameras, "", &dataset); });
  EXPECT_NE(error.find("images.bin: "), std::string::npos) << error;
  EXPECT_NE(error.find(" bytes after the last of the 2 images at byte "), std::string::npos)
      << error;
  EXPECT_NE(error.find("(the count disagrees with the file size)"), std::string::npos) << error;
  images[0] = 100;  // more than fit
  EXPECT_NE(ErrorOf([&] {
              internal::ParseColmapImagesBinary(images, "images.bin", cameras, "", &dataset);
            }).find("images.bin: the header counts 100 images, which need at least 73 bytes each"),
            std::string::npos);
  std::string points = testing::ColmapPointsBinary(model.points);
  points[7] = 1;  // 2^56 + 5 points
  EXPECT_NE(ErrorOf([&] {
              ParseColmapPointsBinary(points, "points3D.bin");
            }).find("points3D.bin: the header counts 72057594037927941 points"),
            std::string::npos);
  points[7] = 0;
  points.pop_back();  // the last point's TRACK length is cut short
  EXPECT_NE(ErrorOf([&] {
              ParseColmapPointsBinary(points, "points3D.bin");
            }).find("points3D.bin: truncated at byte "),
            std::string::npos);
}

TEST_F(ColmapBinaryTest, BadRecordsAreTheTextReadersErrors) {
  ColmapModelRecords model = testing::SmallColmapModel(3);
  model.images[1].camera_id = 9;
  EXPECT_NE(BinaryError(model).find("images.bin image 2 (IMAGE_ID 7, byte "), std::string::npos);
  EXPECT_NE(BinaryError(model).find("): CAMERA_ID 9 is not in cameras.bin"), std::string::npos);

  // The same message after the record's name as the text reader gives after its line's.
  const auto tail = [](const std::string& error) { return error.substr(error.find(": ")); };
  model = testing::SmallColmapModel(3);
  model.images[2].cam_from_world[1] = std::nan("");
  EXPECT_EQ(tail(BinaryError(model)), ": quaternion holds NaN or Inf");
  EXPECT_NE(TextError(model).find("value is not finite"), std::string::npos);  // text: the field
  model = testing::SmallColmapModel(3);
  model.images[0].cam_from_world[0] *= 1.01;
  EXPECT_NE(BinaryError(model).find("images.bin image 1 (IMAGE_ID 5, byte 8): quaternion norm"),
            std::string::npos);
  EXPECT_EQ(tail(BinaryError(model)), tail(TextError(model)));
  model = testing::SmallColmapModel(3);
  model.images[0].cam_from_world[0] *= 1 + 1e-4;  // renormalised, as in text
  WriteBinary("small_error", model);
  WriteText("small_error_text", model);
  EXPECT_EQ(ReadDataset(dir_ / "small_error", {DatasetFormat::kAuto, Split::kTest})
                .frames[0]
                .world_from_cam.rotation.coeffs(),
            ReadDataset(dir_ / "small_error_text", {DatasetFormat::kAuto, Split::kTest})
                .frames[0]
                .world_from_cam.rotation.coeffs());

  model = testing::SmallColmapModel(3);
  model.cameras[1].model_id = 7;  // FOV: COLMAP has it, the text reader refuses it
  model.cameras[1].params = {50, 50, 32, 24, 0.1};
  EXPECT_EQ(BinaryError(model),
            (dir_ / "bad" / "cameras.bin").string() +
                " camera 2 (CAMERA_ID 1, byte 96): unsupported COLMAP camera model 'FOV'");
  EXPECT_EQ(tail(BinaryError(model)), tail(TextError(model)));
  model.cameras[1].model_id = 42;
  EXPECT_EQ(tail(BinaryError(model)), ": unknown COLMAP camera MODEL_ID 42 (COLMAP's are 0 to 11)");
  model.cameras[1].model_id = 1;
  model.cameras[1].params = {50, 50, 32, std::nan("")};
  EXPECT_EQ(tail(BinaryError(model)), ": PARAMS[3] is not finite");
  model.cameras[1].params = {50, -50, 32, 24};
  EXPECT_EQ(tail(BinaryError(model)), tail(TextError(model)));
  model = testing::SmallColmapModel(3);
  model.cameras[0].width = 0;
  EXPECT_EQ(tail(BinaryError(model)), tail(TextError(model)));
  model = testing::SmallColmapModel(3);
  model.images[0].name.clear();
  EXPECT_EQ(tail(BinaryError(model)), ": NAME is empty");
}

// The text and binary models find `images` beside the model folder or its
// parents from a relative path as from an absolute one.
TEST_F(ColmapBinaryTest, RelativePathsFindTheImagesFromAnyWorkingFolder) {
  const ColmapModelRecords model = testing::SmallColmapModel(4);
  WriteBinary("project/sparse/0", model);
  WriteText("project/text", model);
  CreateDirectories(dir_ / "project" / "images");
  CreateDirectories(dir_ / "elsewhere");
  const fs::path project = fs::weakly_canonical(dir_ / "project");
  for (const char* model_folder : {"sparse/0", "text"}) {
    const Dataset absolute = ReadDataset(project / model_folder);
    EXPECT_EQ(absolute.frames[0].image_path, project / "images" / absolute.frames[0].name);
    std::vector<Dataset> relative;
    {
      WorkingFolder here(dir_ / "project");
      relative.push_back(ReadDataset(model_folder));
      relative.push_back(ReadDataset(std::string(model_folder) + "/"));
      relative.push_back(ReadDataset("."));  // the project: its sparse/0 model
    }
    {
      WorkingFolder here(dir_ / "elsewhere");
      relative.push_back(ReadDataset(fs::path("..") / "project" / model_folder));
    }
    for (size_t i = 0; i < relative.size(); ++i) {
      if (i == 2) continue;  // "." is the sparse/0 model, checked below
      Dataset same_root = relative[i];
      same_root.root = absolute.root;
      EXPECT_EQ(Differences(same_root, absolute), std::vector<std::string>{})
          << model_folder << " reading " << i;
    }
    Dataset dot = relative[2];
    EXPECT_EQ(dot.frames[0].image_path, project / "images" / dot.frames[0].name);
  }
}

// The real capture's text model (room/text) and binary model (room/sparse/0)
// are COLMAP's two writings of one reconstruction.
TEST(ColmapRoom, TextAndBinaryModelsAreTheSame) {
  if (!fs::is_directory(kRoom / "sparse" / "0") || !fs::is_directory(kRoom / "text")) {
    GTEST_SKIP() << kRoom << " is absent (../shared/data: see its README)";
  }
  const Dataset text = BothSplits(kRoom / "text");
  const Dataset binary = BothSplits(kRoom / "sparse" / "0");
  ASSERT_EQ(binary.frames.size(), 35u);
  // COLMAP wrote the text with 17 digits: names, order, intrinsics,
  // distortion and 33 of the 35 poses are the same doubles. Two poses are not,
  // and the difference is in the files: the quaternions of 0028.jpg and
  // 0021.jpg differ in the last digit (text 0.8606993926595524, binary
  // 0.8606993926595523 for 0028's QW: the text is not the binary's double
  // written out), while TX TY TZ are the same; world_from_cam's translation
  // (-R^T t) then differs to rounding too. Both quaternions are unit to
  // rounding, so both are kept bit for bit.
  const std::vector<std::string> expected = {"frame 1 (0028.jpg) rotation",
                                             "frame 1 (0028.jpg) translation",
                                             "frame 32 (0021.jpg) rotation",
                                             "frame 32 (0021.jpg) translation"};
  std::vector<std::string> differences = Differences(text, binary);
  differences.erase(std::unique(differences.begin(), differences.end()), differences.end());
  EXPECT_EQ(differences, expected);
  for (size_t i = 0; i < text.frames.size(); ++i) {
    const Pose& a = text.frames[i].world_from_cam;
    const Pose& b = binary.frames[i].world_from_cam;
    EXPECT_LE((a.rotation.coeffs() - b.rotation.coeffs()).cwiseAbs().maxCoeff(), 2e-16) << i;
    EXPECT_LE((a.translation - b.translation).cwiseAbs().maxCoeff(), 1e-14) << i;
  }
  EXPECT_EQ(binary.frames[0].image_path,
            fs::weakly_canonical(kRoom) / "images" / binary.frames[0].name);
  EXPECT_TRUE(fs::is_regular_file(binary.frames[0].image_path));
  ASSERT_TRUE(binary.intrinsics && binary.distortion);
  EXPECT_EQ(binary.intrinsics->fx, 903.30969148199449);
  EXPECT_EQ(binary.intrinsics->width, 1920);
  const ColmapPoints text_points = ReadColmapSparsePoints(kRoom / "text");
  const ColmapPoints binary_points = ReadColmapSparsePoints(kRoom / "sparse" / "0");
  EXPECT_EQ(binary_points.size(), 5740u);
  // The same 5,740 points, every coordinate and colour the same, in another
  // order (COLMAP writes them from a hash map).
  EXPECT_TRUE(SortedRows(text_points) == SortedRows(binary_points));
  EXPECT_FALSE(Differences(text_points, binary_points).empty());
}

// room/transforms.json is colmap2nerf's output of the same model: the same
// poses after one similarity (re-oriented, re-centred, scaled).
TEST(ColmapRoom, TransformsJsonIsASimilarityOfTheBinaryModel) {
  if (!fs::is_directory(kRoom / "sparse" / "0") ||
      !fs::is_regular_file(kRoom / "transforms.json")) {
    GTEST_SKIP() << kRoom << " is absent (../shared/data: see its README)";
  }
  const Dataset colmap = BothSplits(kRoom / "sparse" / "0");
  const Dataset nerf = BothSplits(kRoom / "transforms.json");
  std::map<std::string, Pose> colmap_by_file;
  for (const Frame& frame : colmap.frames) colmap_by_file[frame.name] = frame.world_from_cam;
  ASSERT_EQ(nerf.frames.size(), colmap_by_file.size());
  Eigen::Matrix3Xd from(3, nerf.frames.size());  // [3, N], COLMAP world
  Eigen::Matrix3Xd to(3, nerf.frames.size());    // [3, N], transforms.json world
  std::vector<Eigen::Quaterniond> from_rotations, to_rotations;
  for (size_t i = 0; i < nerf.frames.size(); ++i) {
    const std::string file = fs::path(nerf.frames[i].name).filename().string();
    ASSERT_EQ(colmap_by_file.count(file), 1u) << file;
    from.col(static_cast<Eigen::Index>(i)) = colmap_by_file[file].translation;
    to.col(static_cast<Eigen::Index>(i)) = nerf.frames[i].world_from_cam.translation;
    from_rotations.push_back(colmap_by_file[file].rotation);
    to_rotations.push_back(nerf.frames[i].world_from_cam.rotation);
  }
  const SimilarityFit fit = FitSimilarity(from, to);
  const double scale = fit.scale;
  const Eigen::Matrix3d& rotation = fit.rotation;
  double centre_residual = 0;
  double rotation_residual = 0;
  for (Eigen::Index i = 0; i < from.cols(); ++i) {
    const Eigen::Vector3d mapped = scale * rotation * from.col(i) + fit.translation;
    centre_residual = std::max(centre_residual, (mapped - to.col(i)).norm());
    const Eigen::Matrix3d expected = rotation * from_rotations[i].toRotationMatrix();
    rotation_residual = std::max(
        rotation_residual,
        Eigen::AngleAxisd(expected.transpose() * to_rotations[i].toRotationMatrix()).angle());
  }
  // Measured: scale 0.686480, largest centre residual 6.3e-12 transforms.json
  // units (mean camera distance 4), largest rotation residual 4.6e-12 rad:
  // the two agree to the rounding of colmap2nerf's float64 arithmetic.
  EXPECT_NEAR(scale, 0.6865, 1e-4);
  EXPECT_LT(centre_residual, 1e-9);
  EXPECT_LT(rotation_residual, 1e-9);
  std::printf("room: scale %.6f, centre residual %.3g, rotation residual %.3g rad\n",
              scale,
              centre_residual,
              rotation_residual);
}

}  // namespace
}  // namespace posecompass
