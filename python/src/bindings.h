// The pieces of the extension posecompass._core: one Bind* function per file,
// and the Splat object that the I/O, scoring and rendering bindings share.
#pragma once

#include <pybind11/pybind11.h>

#include <memory>
#include <mutex>

#include "posecompass/render/prepared_scene.h"
#include "posecompass/scene/gaussians.h"

namespace posecompass::python {

namespace py = pybind11;

// A 3DGS scene as read (raw, pre-activation terms) and, built on first use,
// its PreparedScene for rendering. Thread safe: renders share one prepared scene.
class Splat {
 public:
  explicit Splat(GaussianScene scene) : scene_(std::move(scene)) {}
  const GaussianScene& scene() const { return scene_; }
  const PreparedScene& Prepared() const {
    std::call_once(prepared_once_, [this] { prepared_ = std::make_unique<PreparedScene>(scene_); });
    return *prepared_;
  }

 private:
  GaussianScene scene_;
  mutable std::once_flag prepared_once_;
  mutable std::unique_ptr<PreparedScene> prepared_;
};

void BindIo(py::module_& m);       // bind_io.cc: datasets, cameras, splats, pose and score files
void BindRanking(py::module_& m);  // bind_ranking.cc: candidates, score, select, evaluate
void BindRender(py::module_& m);   // bind_render.cc: render

}  // namespace posecompass::python
