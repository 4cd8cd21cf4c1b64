// One translation unit of ipilc._core (module.cpp calls it): expose_reference.hpp compiled on its own, so that
// no single compiler holds every instantiation of the bindings at once (lower peak memory).
#include "expose_reference.hpp"

namespace ipilc_py {
void bind_reference(py::module_& m) { expose_reference(m); }
}  // namespace ipilc_py
