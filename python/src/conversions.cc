#include "conversions.h"

#include <fmt/format.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>

#include "posecompass/io/dataset.h"
#include "posecompass/util/error.h"

namespace posecompass::python {
namespace {

// From this many rows on, poses are converted on every core.
constexpr size_t kParallelRows = 4096;

template <class Body>
void ParallelRows(size_t n, const Body& body) {
  tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 1024),
                    [&](const tbb::blocked_range<size_t>& range) {
                      for (size_t i = range.begin(); i != range.end(); ++i) body(i);
                    });
}

}  // namespace

std::vector<Pose> PosesFromArray(const py::handle& object, const std::string& what) {
  PC_CHECK_INPUT(!object.is_none(), "{}: expected an array of poses, got None", what);
  DoubleArray array;
  try {
    array = py::cast<DoubleArray>(object);
  } catch (const py::cast_error&) {
    ThrowInputError("{}: expected a float array of shape [N, 4, 4] or [N, 7]", what);
  }
  const bool matrices = array.ndim() == 3 && array.shape(1) == 4 && array.shape(2) == 4;
  const bool vectors = array.ndim() == 2 && array.shape(1) == 7;
  PC_CHECK_INPUT(matrices || vectors,
                 "{}: expected shape [N, 4, 4] or [N, 7], got {} dimensions",
                 what,
                 array.ndim());
  const auto n = static_cast<size_t>(array.shape(0));
  const double* data = array.data();
  std::vector<Pose> poses(n);
  // The row's name is formatted only for an error message (formatting it for
  // every row was most of the module's overhead on 10,000 candidates).
  const auto where = [&](size_t i) { return fmt::format("{}[{}]", what, i); };
  const auto convert = [&](size_t i) {
    Pose& pose = poses[i];
    if (matrices) {
      const Eigen::Map<const Eigen::Matrix<double, 4, 4, Eigen::RowMajor>> m(data + 16 * i);
      PC_CHECK_INPUT(m.allFinite(), "{}: the matrix holds NaN or Inf", where(i));
      try {
        pose.rotation = RotationFromMatrixChecked(m.topLeftCorner<3, 3>(), what);
      } catch (const InputError&) {
        pose.rotation = RotationFromMatrixChecked(m.topLeftCorner<3, 3>(), where(i));  // throws
      }
      pose.translation = m.topRightCorner<3, 1>();
    } else {
      const double* v = data + 7 * i;
      for (int c = 0; c < 7; ++c) {
        PC_CHECK_INPUT(std::isfinite(v[c]), "{}: value {} is not finite", where(i), c);
      }
      pose.translation = Eigen::Vector3d(v[0], v[1], v[2]);
      const Eigen::Quaterniond q(v[3], v[4], v[5], v[6]);
      try {
        pose.rotation = NormalizeQuaternionChecked(q, what);
      } catch (const InputError&) {
        pose.rotation = NormalizeQuaternionChecked(q, where(i));  // throws
      }
    }
  };
  // Large arrays in parallel (no Python object is touched); on a bad row the
  // rows are converted again in order, so the error names the first one.
  std::atomic<bool> failed{false};
  if (n >= kParallelRows) {
    ParallelRows(n, [&](size_t i) {
      try {
        convert(i);
      } catch (const InputError&) {
        failed.store(true, std::memory_order_relaxed);
      }
    });
  }
  if (n < kParallelRows || failed) {
    for (size_t i = 0; i < n; ++i) convert(i);
  }
  return poses;
}

DoubleArray PosesToMatrices(const std::vector<Pose>& poses) {
  DoubleArray array({static_cast<py::ssize_t>(poses.size()), py::ssize_t{4}, py::ssize_t{4}});
  double* data = array.mutable_data();
  for (size_t i = 0; i < poses.size(); ++i) {
    Eigen::Map<Eigen::Matrix<double, 4, 4, Eigen::RowMajor>>(data + 16 * i) = poses[i].ToMatrix();
  }
  return array;
}

DoubleArray PosesToVectors(const std::vector<Pose>& poses) {
  DoubleArray array({static_cast<py::ssize_t>(poses.size()), py::ssize_t{7}});
  double* data = array.mutable_data();
  const auto convert = [&](size_t i) {
    const Eigen::Quaterniond q = CanonicalQuaternion(poses[i].rotation);
    const Eigen::Vector3d& t = poses[i].translation;
    const double row[7] = {t.x(), t.y(), t.z(), q.w(), q.x(), q.y(), q.z()};
    std::memcpy(data + 7 * i, row, sizeof(row));
  };
  if (poses.size() >= kParallelRows) {
    ParallelRows(poses.size(), convert);
  } else {
    for (size_t i = 0; i < poses.size(); ++i) convert(i);
  }
  return array;
}

std::vector<double> FiniteVector(const py::handle& object, long expected, const std::string& what) {
  DoubleArray array;
  try {
    array = py::cast<DoubleArray>(object);
  } catch (const py::cast_error&) {
    ThrowInputError("{}: expected a 1-D float array", what);
  }
  PC_CHECK_INPUT(
      array.ndim() == 1, "{}: expected a 1-D array, got {} dimensions", what, array.ndim());
  const auto n = static_cast<long>(array.shape(0));
  PC_CHECK_INPUT(expected < 0 || n == expected,
                 "{}: expected {} values (one per training pose), got {}",
                 what,
                 expected,
                 n);
  std::vector<double> values(array.data(), array.data() + n);
  for (size_t i = 0; i < values.size(); ++i) {
    PC_CHECK_INPUT(std::isfinite(values[i]), "{}: value {} is {}", what, i, values[i]);
  }
  return values;
}

Intrinsics CameraFromObject(const py::handle& camera) {
  PC_CHECK_INPUT(!camera.is_none(), "camera: rendering needs a camera");
  if (py::isinstance<py::str>(camera) || py::hasattr(camera, "__fspath__")) {
    return ReadCamera(py::str(camera).cast<std::string>());
  }
  Intrinsics intrinsics;
  if (py::isinstance<Intrinsics>(camera)) {
    intrinsics = camera.cast<Intrinsics>();
  } else if (py::isinstance<py::dict>(camera)) {
    const py::dict d = camera.cast<py::dict>();
    for (const char* key : {"fx", "fy", "cx", "cy", "width", "height"}) {
      PC_CHECK_INPUT(d.contains(key), "camera: the dict has no key '{}'", key);
    }
    intrinsics.fx = d["fx"].cast<double>();
    intrinsics.fy = d["fy"].cast<double>();
    intrinsics.cx = d["cx"].cast<double>();
    intrinsics.cy = d["cy"].cast<double>();
    intrinsics.width = d["width"].cast<int>();
    intrinsics.height = d["height"].cast<int>();
  } else {
    ThrowInputError("camera: expected a posecompass.Camera, a dict or a path");
  }
  intrinsics.Check("camera");
  return intrinsics;
}

py::array_t<float> ImageToArray(const Image& image, bool squeeze) {
  std::vector<py::ssize_t> shape = {image.height, image.width};
  if (!(squeeze && image.channels == 1)) shape.push_back(image.channels);
  py::array_t<float> array(shape);
  std::memcpy(array.mutable_data(), image.data.data(), image.data.size() * sizeof(float));
  return array;
}

}  // namespace posecompass::python
