// The extension module ipilc._core: the expose_*.hpp layers put together.
#include "expose_analysis.hpp"
#include "expose_checks.hpp"
#include "expose_gains.hpp"
#include "expose_online.hpp"
#include "expose_reference.hpp"
#include "expose_run.hpp"
#include "expose_types.hpp"

PYBIND11_MODULE(_core, m) {
  m.doc() = "ipilc C++ core: IPILC on a CARIMA model (header-only Eigen), exposed thinly.";
  ipilc_py::expose_checks(m);  // Status first: the classes' check() return it
  ipilc_py::expose_types(m);
  ipilc_py::expose_run(m);
  ipilc_py::expose_online(m);
  ipilc_py::expose_reference(m);
  ipilc_py::expose_gains(m);
  ipilc_py::expose_analysis(m);
}
