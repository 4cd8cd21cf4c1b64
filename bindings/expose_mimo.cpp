// One translation unit of ipilc._core: the multivariable layer (expose_mimo.hpp).
#include "expose_mimo.hpp"

namespace ipilc_py {
void bind_mimo(py::module_& m) { expose_mimo(m); }
}  // namespace ipilc_py
