// Datasets, cameras, splats and the pose / score files, as Python objects.
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <cmath>
#include <cstring>
#include <map>

#include "bindings.h"
#include "conversions.h"
#include "posecompass/image/image_io.h"
#include "posecompass/io/dataset.h"
#include "posecompass/io/pose_table.h"
#include "posecompass/scene/scene_io.h"
#include "posecompass/util/error.h"

namespace posecompass::python {
namespace {

// A dataset split as Python sees it; the arrays are built once.
struct PyDataset {
  std::string root;
  std::string format;
  std::string split;
  std::vector<std::string> names;
  std::vector<std::string> image_paths;
  std::optional<Intrinsics> intrinsics;
  DoubleArray poses;         // [N, 4, 4]
  DoubleArray pose_vectors;  // [N, 7]
};

PyDataset ReadPyDataset(const std::filesystem::path& path,
                        const std::string& format,
                        const std::string& split) {
  DatasetOptions options;
  options.format = ParseDatasetFormat(format, "format");
  options.split = ParseSplit(split);
  const Dataset dataset = ReadDataset(path, options);
  PyDataset out;
  out.root = dataset.root.string();
  out.format = std::string(DatasetFormatName(dataset.format));
  out.split = std::string(SplitName(dataset.split));
  out.names = dataset.Names();
  for (const Frame& frame : dataset.frames) out.image_paths.push_back(frame.image_path.string());
  out.intrinsics = dataset.intrinsics;
  const std::vector<Pose> poses = dataset.Poses();
  out.poses = PosesToMatrices(poses);
  out.pose_vectors = PosesToVectors(poses);
  return out;
}

// A [N, columns] float32 copy of a scene array (columns = 0: [N]).
py::array_t<float> SceneArray(const std::vector<float>& values, size_t n, size_t columns) {
  std::vector<py::ssize_t> shape = {static_cast<py::ssize_t>(n)};
  if (columns > 0) shape.push_back(static_cast<py::ssize_t>(columns));
  py::array_t<float> array(shape);
  std::memcpy(array.mutable_data(), values.data(), values.size() * sizeof(float));
  return array;
}

// Copies `array` (float32, `shape` with -1 for N) into `out`, checking the shape.
void CopySceneArray(const py::handle& object,
                    const std::vector<long>& shape,
                    const char* what,
                    std::vector<float>* out) {
  FloatArray array;
  try {
    array = py::cast<FloatArray>(object);
  } catch (const py::cast_error&) {
    ThrowInputError("Splat.from_arrays: {} is not a float array", what);
  }
  bool ok = array.ndim() == static_cast<py::ssize_t>(shape.size());
  for (size_t d = 0; ok && d < shape.size(); ++d) {
    ok = shape[d] < 0 || array.shape(static_cast<py::ssize_t>(d)) == shape[d];
  }
  std::string expected;
  for (long s : shape) expected += (expected.empty() ? "" : ", ") + std::to_string(s);
  PC_CHECK_INPUT(
      ok, "Splat.from_arrays: {} must have shape [{}] (N = positions' rows)", what, expected);
  out->assign(array.data(), array.data() + array.size());
}

std::shared_ptr<Splat> SplatFromArrays(const py::object& positions,
                                       const py::object& log_scales,
                                       const py::object& rotations,
                                       const py::object& opacity_logits,
                                       const py::object& sh) {
  GaussianScene scene;
  CopySceneArray(positions, {-1, 3}, "positions", &scene.positions);
  const long n = static_cast<long>(scene.positions.size() / 3);
  CopySceneArray(log_scales, {n, 3}, "log_scales", &scene.log_scales);
  CopySceneArray(rotations, {n, 4}, "rotations", &scene.rotations);
  CopySceneArray(opacity_logits, {n}, "opacity_logits", &scene.opacity_logits);
  const FloatArray sh_array = py::cast<FloatArray>(sh);
  PC_CHECK_INPUT(sh_array.ndim() == 3 && sh_array.shape(0) == n && sh_array.shape(1) == 3,
                 "Splat.from_arrays: sh must have shape [N, 3, K] with K = 1, 4, 9 or 16");
  const long k = static_cast<long>(sh_array.shape(2));
  const int degree = static_cast<int>(std::lround(std::sqrt(static_cast<double>(k)))) - 1;
  PC_CHECK_INPUT(degree >= 0 && degree <= 3 && (degree + 1) * (degree + 1) == k,
                 "Splat.from_arrays: sh has {} coefficients per channel (expected 1, 4, 9 or 16)",
                 k);
  scene.sh_degree = degree;
  CopySceneArray(sh, {n, 3, k}, "sh", &scene.sh);
  for (size_t i = 0; i < scene.positions.size(); ++i) {
    PC_CHECK_INPUT(
        std::isfinite(scene.positions[i]), "Splat.from_arrays: positions[{}] is not finite", i / 3);
  }
  return std::make_shared<Splat>(std::move(scene));
}

// The pose table of `poses` with `names` and one extra column per entry of `columns`.
PoseTable MakePoseTable(const py::object& poses_object,
                        const std::vector<std::string>& names,
                        const std::map<std::string, std::vector<std::string>>& columns) {
  const std::vector<Pose> poses = PosesFromArray(poses_object, "poses");
  PC_CHECK_INPUT(names.size() == poses.size(),
                 "write_poses: {} names for {} poses",
                 names.size(),
                 poses.size());
  PoseTable table;
  for (const auto& [column, values] : columns) {
    PC_CHECK_INPUT(values.size() == poses.size(),
                   "write_poses: column '{}' has {} values for {} poses",
                   column,
                   values.size(),
                   poses.size());
    table.extra_columns.push_back(column);
  }
  for (size_t i = 0; i < poses.size(); ++i) {
    std::vector<std::string> extra;
    for (const auto& entry : columns) extra.push_back(entry.second[i]);
    table.Add(names[i], poses[i], std::move(extra));
  }
  return table;
}

}  // namespace

void BindIo(py::module_& m) {
  py::class_<Intrinsics>(
      m, "Camera", "Pinhole intrinsics: pixels, u = fx * x / z + cx (pixel centres at +0.5).")
      .def(py::init([](double fx, double fy, double cx, double cy, int width, int height) {
             Intrinsics camera{fx, fy, cx, cy, width, height};
             camera.Check("Camera");
             return camera;
           }),
           py::arg("fx"),
           py::arg("fy"),
           py::arg("cx"),
           py::arg("cy"),
           py::arg("width"),
           py::arg("height"),
           "A camera; throws InputError unless sizes and focal lengths are positive.")
      .def_readonly("fx", &Intrinsics::fx)
      .def_readonly("fy", &Intrinsics::fy)
      .def_readonly("cx", &Intrinsics::cx)
      .def_readonly("cy", &Intrinsics::cy)
      .def_readonly("width", &Intrinsics::width)
      .def_readonly("height", &Intrinsics::height)
      .def("scaled_to_width",
           &Intrinsics::ScaledToWidth,
           py::arg("width"),
           "fx, fy, cx, cy scaled by s = width / self.width; height = round(height * s).")
      .def("__repr__", [](const Intrinsics& c) {
        return fmt::format("Camera(fx={}, fy={}, cx={}, cy={}, width={}, height={})",
                           c.fx,
                           c.fy,
                           c.cx,
                           c.cy,
                           c.width,
                           c.height);
      });

  m.def(
      "read_camera",
      [](const std::filesystem::path& path) { return ReadCamera(path); },
      py::arg("path"),
      "Reads a camera.json ({width,height,fx,fy,cx,cy}) or the intrinsics of a dataset.");

  py::class_<PyDataset>(m, "Dataset", "One split of a localization dataset (DESIGN §3).")
      .def_readonly("root", &PyDataset::root, "The folder or file that was read.")
      .def_readonly(
          "format", &PyDataset::format, "'7scenes', 'cambridge', 'colmap', 'nerf' or 'csv'.")
      .def_readonly("split", &PyDataset::split, "'train' or 'test'.")
      .def_readonly("names", &PyDataset::names, "Frame names, [N].")
      .def_readonly(
          "image_paths", &PyDataset::image_paths, "Image file of every frame, [N] (may not exist).")
      .def_readonly("intrinsics",
                    &PyDataset::intrinsics,
                    "The pinhole camera, or None when the format has none.")
      .def_readonly("poses", &PyDataset::poses, "[N, 4, 4] float64 world_from_cam, OpenCV axes.")
      .def_readonly(
          "pose_vectors",
          &PyDataset::pose_vectors,
          "[N, 7] float64 tx, ty, tz, qw, qx, qy, qz: the exact doubles (no matrix round trip).")
      .def("__len__", [](const PyDataset& d) { return d.names.size(); })
      .def("__repr__", [](const PyDataset& d) {
        return fmt::format("Dataset('{}', format='{}', split='{}', frames={})",
                           d.root,
                           d.format,
                           d.split,
                           d.names.size());
      });

  m.def("read_dataset",
        &ReadPyDataset,
        py::arg("path"),
        py::arg("format") = "auto",
        py::arg("split") = "train",
        "Reads a split of any dataset: 7-Scenes, Cambridge, COLMAP text, NeRF transforms.json\n"
        "or a pose CSV (format 'auto' detects it from the path). Returns a Dataset.");

  py::class_<Splat, std::shared_ptr<Splat>>(
      m, "Splat", "A 3D Gaussian Splatting scene (raw graphdeco-inria terms).")
      .def_static("from_arrays",
                  &SplatFromArrays,
                  py::arg("positions"),
                  py::arg("log_scales"),
                  py::arg("rotations"),
                  py::arg("opacity_logits"),
                  py::arg("sh"),
                  "A scene from numpy arrays: positions [N,3], log_scales [N,3], rotations [N,4]\n"
                  "(w x y z, normalised when used), opacity_logits [N], sh [N,3,K] channel-major\n"
                  "(K = 1, 4, 9 or 16; k = 0 is f_dc).")
      .def_property_readonly(
          "count", [](const Splat& s) { return s.scene().size(); }, "Number of Gaussians.")
      .def_property_readonly(
          "sh_degree", [](const Splat& s) { return s.scene().sh_degree; }, "SH degree 0..3.")
      .def_property_readonly(
          "positions",
          [](const Splat& s) { return SceneArray(s.scene().positions, s.scene().size(), 3); },
          "[N, 3] float32 copy.")
      .def_property_readonly(
          "log_scales",
          [](const Splat& s) { return SceneArray(s.scene().log_scales, s.scene().size(), 3); },
          "[N, 3] float32 copy.")
      .def_property_readonly(
          "rotations",
          [](const Splat& s) { return SceneArray(s.scene().rotations, s.scene().size(), 4); },
          "[N, 4] float32 copy (w x y z).")
      .def_property_readonly(
          "opacity_logits",
          [](const Splat& s) { return SceneArray(s.scene().opacity_logits, s.scene().size(), 0); },
          "[N] float32 copy.")
      .def_property_readonly(
          "sh",
          [](const Splat& s) {
            py::array_t<float> flat =
                SceneArray(s.scene().sh,
                           s.scene().size(),
                           3 * static_cast<size_t>(s.scene().sh_coefficients()));
            return flat.reshape({static_cast<py::ssize_t>(s.scene().size()),
                                 py::ssize_t{3},
                                 static_cast<py::ssize_t>(s.scene().sh_coefficients())});
          },
          "[N, 3, K] float32 copy, channel-major.")
      .def("__len__", [](const Splat& s) { return s.scene().size(); })
      .def("__repr__", [](const Splat& s) {
        return fmt::format("Splat(count={}, sh_degree={})", s.scene().size(), s.scene().sh_degree);
      });

  m.def(
      "read_splat",
      [](const std::filesystem::path& path, bool drop_invalid) {
        SceneReadOptions options;
        options.drop_invalid = drop_invalid;
        return std::make_shared<Splat>(ReadScene(path, options));
      },
      py::arg("path"),
      py::arg("drop_invalid") = false,
      "Reads a .ply, .splat or .spz scene; drop_invalid skips Gaussians holding NaN/Inf\n"
      "instead of raising InputError.");
  m.def(
      "write_splat",
      [](const std::filesystem::path& path, const Splat& splat) { WritePly(path, splat.scene()); },
      py::arg("path"),
      py::arg("splat"),
      "Writes the graphdeco-inria binary PLY layout.");

  m.def(
      "write_poses",
      [](const std::filesystem::path& path,
         const py::object& poses,
         const std::vector<std::string>& names,
         const std::map<std::string, std::vector<std::string>>& columns) {
        WritePoseTable(path, MakePoseTable(poses, names, columns));
      },
      py::arg("path"),
      py::arg("poses"),
      py::arg("names"),
      py::arg("columns") = std::map<std::string, std::vector<std::string>>{},
      "Writes a pose CSV (name,tx,ty,tz,qw,qx,qy,qz, then `columns`, a dict of string lists,\n"
      "in key order) with the library's writer: shortest round-trip decimals, qw >= 0.");

  m.def(
      "pose_matrices",
      [](const py::object& poses) { return PosesToMatrices(PosesFromArray(poses, "poses")); },
      py::arg("poses"),
      "Poses ([N, 4, 4] or [N, 7]) as checked [N, 4, 4] world_from_cam matrices.");
  m.def(
      "pose_vectors",
      [](const py::object& poses) { return PosesToVectors(PosesFromArray(poses, "poses")); },
      py::arg("poses"),
      "Poses ([N, 4, 4] or [N, 7]) as [N, 7] rows tx, ty, tz, qw, qx, qy, qz (qw >= 0).");
  m.def(
      "read_image",
      [](const std::filesystem::path& path) { return ImageToArray(ReadImage(path), false); },
      py::arg("path"),
      "Reads a PNG or JPEG as float32 [H, W, C] in [0, 1].");
  m.def(
      "read_npy",
      [](const std::filesystem::path& path) { return ImageToArray(ReadNpy(path), true); },
      py::arg("path"),
      "Reads a float32 .npy image as the library does ([H, W] or [H, W, C]).");
}

}  // namespace posecompass::python
