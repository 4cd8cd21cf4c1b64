// One translation unit of ipilc._core (module.cpp calls it): expose_types.hpp compiled on its own, so that
// no single compiler holds every instantiation of the bindings at once (lower peak memory).
#include "expose_types.hpp"

namespace ipilc_py {
void bind_types(py::module_& m) { expose_types(m); }
}  // namespace ipilc_py
