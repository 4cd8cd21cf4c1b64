// One translation unit of ipilc._core (module.cpp calls it): expose_checks.hpp compiled on its own, so that
// no single compiler holds every instantiation of the bindings at once (lower peak memory).
#include "expose_checks.hpp"

namespace ipilc_py {
void bind_checks(py::module_& m) { expose_checks(m); }
}  // namespace ipilc_py
