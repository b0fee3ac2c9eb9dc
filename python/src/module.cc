// posecompass._core: the library (not the CLI) for Python. The package
// posecompass re-exports it; errors from bad input arrive as
// posecompass.InputError (a ValueError) with the library's one-line message.
#include <pybind11/pybind11.h>

#include "bindings.h"
#include "posecompass/util/error.h"

namespace py = pybind11;

PYBIND11_MODULE(_core, m) {
  m.doc() = "PoseCompass: candidate poses, value-based ranking and CPU 3DGS rendering";
  py::register_exception<posecompass::InputError>(m, "InputError", PyExc_ValueError);
  posecompass::python::BindIo(m);
  posecompass::python::BindRanking(m);
  posecompass::python::BindRender(m);
}
