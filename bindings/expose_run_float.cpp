// One translation unit of ipilc._core: the single-precision run<float> of expose_run.hpp (_core.run
// with float32=True), compiled apart from run<double> (expose_run.cpp).
#include "expose_run.hpp"

namespace ipilc_py {
template py::dict run<float>(const RunArgs&);
}  // namespace ipilc_py
