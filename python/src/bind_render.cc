// render(): batches of CPU 3DGS renders as float32 numpy arrays, rendered with
// the GIL released (DESIGN §6).
#include <pybind11/stl.h>

#include <cstring>
#include <memory>
#include <mutex>
#include <span>

#include "bindings.h"
#include "conversions.h"
#include "posecompass/geometry/similarity.h"
#include "posecompass/io/dataset.h"
#include "posecompass/render/renderer.h"
#include "posecompass/util/error.h"

namespace posecompass::python {
namespace {

// Output bytes of one frame: rgb, alpha and depth, float32.
size_t FrameBytes(const Intrinsics& camera) {
  return static_cast<size_t>(camera.width) * static_cast<size_t>(camera.height) * 5 * sizeof(float);
}

// A splat, a camera and a renderer that keeps its buffers between calls; the
// renderer (and its thread pool) is created on first use, in the process that
// renders.
class PyRenderer {
 public:
  PyRenderer(std::shared_ptr<Splat> splat,
             Intrinsics camera,
             RenderOptions options,
             const Similarity& splat_from_world)
      : splat_(std::move(splat)),
        camera_(camera),
        options_(options),
        splat_from_world_(splat_from_world) {}

  const Intrinsics& camera() const { return camera_; }
  const Similarity& splat_from_world() const { return splat_from_world_; }

  // Renders poses (splat frame) into new arrays: rgb [B,H,W,3], alpha, depth [B,H,W].
  py::dict RenderSplatPoses(std::span<const Pose> poses) {
    const auto b = static_cast<py::ssize_t>(poses.size());
    const py::ssize_t h = camera_.height;
    const py::ssize_t w = camera_.width;
    py::array_t<float> rgb({b, h, w, py::ssize_t{3}});
    py::array_t<float> alpha({b, h, w});
    py::array_t<float> depth({b, h, w});
    float* rgb_out = rgb.mutable_data();
    float* alpha_out = alpha.mutable_data();
    float* depth_out = depth.mutable_data();
    const auto depth_scale = static_cast<float>(1.0 / splat_from_world_.scale);
    {
      py::gil_scoped_release release;
      std::lock_guard<std::mutex> lock(mutex_);
      if (!renderer_) renderer_ = std::make_unique<Renderer>(options_);
      // Each frame is copied into the arrays by the thread that rendered it,
      // while it is still in that core's cache (a copy after the batch would
      // stream the whole batch through memory once more: 7% of a 160x120
      // render).
      const size_t pixels = static_cast<size_t>(h) * static_cast<size_t>(w);
      renderer_->RenderEach(
          splat_->Prepared(), poses, camera_, [&](size_t i, const RenderResult& frame) {
            std::memcpy(
                rgb_out + 3 * pixels * i, frame.rgb.data.data(), 3 * pixels * sizeof(float));
            std::memcpy(alpha_out + pixels * i, frame.alpha.data.data(), pixels * sizeof(float));
            float* depth_frame = depth_out + pixels * i;
            std::memcpy(depth_frame, frame.depth.data.data(), pixels * sizeof(float));
            if (depth_scale != 1.0f) {
              for (size_t p = 0; p < pixels; ++p) depth_frame[p] *= depth_scale;
            }
          });
    }
    py::dict out;
    out["rgb"] = rgb;
    out["alpha"] = alpha;
    out["depth"] = depth;
    return out;
  }

  // Poses in the dataset frame, as numpy.
  py::dict RenderPoses(const py::object& poses_object) {
    std::vector<Pose> poses = PosesFromArray(poses_object, "poses");
    for (Pose& pose : poses) pose = splat_from_world_.TransformPose(pose);
    return RenderSplatPoses(poses);
  }

 private:
  std::shared_ptr<Splat> splat_;
  Intrinsics camera_;
  RenderOptions options_;
  Similarity splat_from_world_;
  std::mutex mutex_;  // one caller at a time per Renderer
  std::unique_ptr<Renderer> renderer_;
};

// Iterates over the poses in batches of one PyRenderer.
class RenderIterator {
 public:
  RenderIterator(std::shared_ptr<PyRenderer> renderer, std::vector<Pose> splat_poses, size_t batch)
      : renderer_(std::move(renderer)), poses_(std::move(splat_poses)), batch_(batch) {}

  size_t batches() const { return (poses_.size() + batch_ - 1) / batch_; }

  py::dict Next() {
    if (next_ >= poses_.size()) throw py::stop_iteration();
    const size_t begin = next_;
    const size_t count = std::min(batch_, poses_.size() - begin);
    next_ += count;
    py::dict out = renderer_->RenderSplatPoses(std::span<const Pose>(poses_).subspan(begin, count));
    out["index"] =
        py::slice(static_cast<py::ssize_t>(begin), static_cast<py::ssize_t>(begin + count), 1);
    return out;
  }

 private:
  std::shared_ptr<PyRenderer> renderer_;
  std::vector<Pose> poses_;  // [frames], splat frame
  size_t batch_;
  size_t next_ = 0;
};

// The renderer of render() and posecompass.Renderer: camera resized, options checked.
std::shared_ptr<PyRenderer> MakeRenderer(std::shared_ptr<Splat> splat,
                                         const py::object& camera_object,
                                         int threads,
                                         std::optional<int> width,
                                         std::optional<int> height,
                                         std::array<float, 3> background,
                                         const py::object& splat_from_world) {
  PC_CHECK_INPUT(splat != nullptr, "render: splat is None");
  PC_CHECK_INPUT(threads >= 0, "render: threads must be >= 0 (got {})", threads);
  Intrinsics camera = CameraFromObject(camera_object);
  PC_CHECK_INPUT(!height || width, "render: height needs width");
  if (width && height) {
    camera = camera.Resized(*width, *height);
  } else if (width) {
    PC_CHECK_INPUT(*width > 0, "render: width must be positive (got {})", *width);
    camera = camera.ScaledToWidth(*width);
  }
  camera.Check("render camera");
  RenderOptions options;
  options.threads = threads;
  options.background = background;
  options.Check();
  const Similarity from_world = splat_from_world.is_none()
                                    ? Similarity{}
                                    : ReadSimilarity(py::str(splat_from_world).cast<std::string>());
  return std::make_shared<PyRenderer>(std::move(splat), camera, options, from_world);
}

RenderIterator Render(std::shared_ptr<Splat> splat,
                      const py::object& poses_object,
                      const py::object& camera_object,
                      int threads,
                      long long batch,
                      std::optional<int> width,
                      std::optional<int> height,
                      std::array<float, 3> background,
                      long long max_batch_bytes,
                      const py::object& splat_from_world) {
  PC_CHECK_INPUT(batch >= 1, "render: batch must be at least 1 (got {})", batch);
  PC_CHECK_INPUT(max_batch_bytes > 0, "render: max_batch_bytes must be positive");
  auto renderer = MakeRenderer(
      std::move(splat), camera_object, threads, width, height, background, splat_from_world);
  std::vector<Pose> poses = PosesFromArray(poses_object, "poses");
  const Intrinsics& camera = renderer->camera();
  const size_t frames = std::min(static_cast<size_t>(batch), std::max<size_t>(poses.size(), 1));
  const size_t bytes = frames * FrameBytes(camera);
  PC_CHECK_INPUT(
      bytes <= static_cast<size_t>(max_batch_bytes),
      "render: a batch of {} frames at {}x{} needs {} bytes, more than max_batch_bytes = "
      "{}; lower batch or width",
      frames,
      camera.width,
      camera.height,
      bytes,
      max_batch_bytes);
  for (Pose& pose : poses) pose = renderer->splat_from_world().TransformPose(pose);
  return RenderIterator(std::move(renderer), std::move(poses), static_cast<size_t>(batch));
}

}  // namespace

void BindRender(py::module_& m) {
  py::class_<PyRenderer, std::shared_ptr<PyRenderer>>(
      m, "Renderer", "A splat, a camera and a CPU renderer that keeps its buffers between calls.")
      .def(py::init(&MakeRenderer),
           py::arg("splat"),
           py::arg("camera"),
           py::kw_only(),
           py::arg("threads") = 0,
           py::arg("width") = py::none(),
           py::arg("height") = py::none(),
           py::arg("background") = std::array<float, 3>{0, 0, 0},
           py::arg("splat_from_world") = py::none(),
           "As render()'s arguments. The thread pool starts on the first render().")
      .def_property_readonly("camera", &PyRenderer::camera, "The (resized) render camera.")
      .def("render",
           &PyRenderer::RenderPoses,
           py::arg("poses"),
           "Renders poses ([B, 4, 4] or [B, 7]) into a dict of rgb [B,H,W,3], alpha and depth\n"
           "[B,H,W] float32, with the GIL released. One call at a time per Renderer.");
  py::class_<RenderIterator>(m, "RenderIterator", "Batches of renders; see render().")
      .def("__iter__", [](RenderIterator& it) -> RenderIterator& { return it; })
      .def("__next__", &RenderIterator::Next)
      .def("__len__", &RenderIterator::batches, "Number of batches.");
  m.def("render",
        &Render,
        py::arg("splat"),
        py::arg("poses"),
        py::arg("camera"),
        py::kw_only(),
        py::arg("threads") = 0,
        py::arg("batch") = 16,
        py::arg("width") = py::none(),
        py::arg("height") = py::none(),
        py::arg("background") = std::array<float, 3>{0, 0, 0},
        py::arg("max_batch_bytes") = 2LL << 30,
        py::arg("splat_from_world") = py::none(),
        "Renders poses ([N, 4, 4] or [N, 7] world_from_cam) of a Splat with the CPU renderer.\n"
        "camera: posecompass.Camera, a dict or a camera.json path; width (and height) resize\n"
        "it as `posecompass render --width/--height`. Returns an iterator of dicts, one per\n"
        "batch of up to `batch` frames: rgb [B,H,W,3], alpha [B,H,W], depth [B,H,W] (float32,\n"
        "depth in dataset units) and index (the slice of poses). The GIL is released while\n"
        "rendering; threads = 0 uses every core. A batch needing more than max_batch_bytes\n"
        "(default 2 GiB) of output raises InputError before anything is allocated.");
}

}  // namespace posecompass::python
