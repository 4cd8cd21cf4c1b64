// One translation unit of ipilc._core (module.cpp calls it): expose_gains.hpp compiled on its own, so that
// no single compiler holds every instantiation of the bindings at once (lower peak memory).
#include "expose_gains.hpp"

namespace ipilc_py {
void bind_gains(py::module_& m) { expose_gains(m); }
}  // namespace ipilc_py
