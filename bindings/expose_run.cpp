// One translation unit of ipilc._core: _core.run (expose_run.hpp) and its double-precision run<double>;
// run<float> is compiled in expose_run_float.cpp.
#include "expose_run.hpp"

namespace ipilc_py {
template py::dict run<double>(const RunArgs&);
void bind_run(py::module_& m) { expose_run(m); }
}  // namespace ipilc_py
