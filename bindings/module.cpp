// The extension module ipilc._core: the expose_*.hpp layers put together. Each layer is compiled in
// its own translation unit (expose_*.cpp, defining bind_*), which lowers the peak memory of the
// build (docs/getting-started.md, Build); here they are only declared and called, in order.
#include <pybind11/pybind11.h>

namespace ipilc_py {
namespace py = pybind11;
void bind_analysis(py::module_& m);
void bind_checks(py::module_& m);
void bind_gains(py::module_& m);
void bind_mimo(py::module_& m);
void bind_online(py::module_& m);
void bind_reference(py::module_& m);
void bind_run(py::module_& m);
void bind_types(py::module_& m);
}  // namespace ipilc_py

PYBIND11_MODULE(_core, m) {
  m.doc() = "ipilc C++ core: IPILC on a CARIMA model (header-only Eigen), exposed thinly.";
  ipilc_py::bind_checks(m);  // Status first: the classes' check() return it
  ipilc_py::bind_types(m);
  ipilc_py::bind_run(m);
  ipilc_py::bind_reference(m);
  ipilc_py::bind_gains(m);
  ipilc_py::bind_mimo(m);  // CarimaMimo before OnlineMimo and batch_map_mimo name it in their signatures
  ipilc_py::bind_online(m);
  ipilc_py::bind_analysis(m);
}
