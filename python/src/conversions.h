// Conversions between numpy arrays and the library's types, shared by the
// binding files. Bad arrays throw posecompass::InputError (Python's
// posecompass.InputError) naming the argument and the index.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <optional>
#include <string>
#include <vector>

#include "posecompass/geometry/camera.h"
#include "posecompass/geometry/pose.h"
#include "posecompass/image/image.h"

namespace posecompass::python {

namespace py = pybind11;

using DoubleArray = py::array_t<double, py::array::c_style | py::array::forcecast>;
using FloatArray = py::array_t<float, py::array::c_style | py::array::forcecast>;

// Poses from `array`: [N, 4, 4] world_from_cam matrices (rotation checked as a
// dataset's, DESIGN §3) or [N, 7] rows tx, ty, tz, qw, qx, qy, qz (the pose CSV
// columns, normalised as the CSV reader does, so the same numbers give the same
// doubles). `what` names the argument in messages.
std::vector<Pose> PosesFromArray(const py::handle& array, const std::string& what);

// [N, 4, 4] float64 world_from_cam matrices.
DoubleArray PosesToMatrices(const std::vector<Pose>& poses);
// [N, 7] float64 rows tx, ty, tz, qw, qx, qy, qz with qw >= 0 (what the CSV writer writes).
DoubleArray PosesToVectors(const std::vector<Pose>& poses);

// A 1-D float64 array of length `expected` (any length when expected < 0);
// NaN or Inf is an InputError naming `what` and the index.
std::vector<double> FiniteVector(const py::handle& array, long expected, const std::string& what);

// An Intrinsics from a camera: an object with fx, fy, cx, cy, width, height
// attributes (posecompass.Camera), a dict with those keys, or a path (camera.json
// or a dataset with intrinsics, as ReadCamera).
Intrinsics CameraFromObject(const py::handle& camera);

// A copy of `image` as float32 [H, W, C] (or [H, W] when `squeeze` and C == 1).
py::array_t<float> ImageToArray(const Image& image, bool squeeze);

}  // namespace posecompass::python
