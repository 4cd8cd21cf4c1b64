// One translation unit of ipilc._core (module.cpp calls it): expose_online.hpp compiled on its own, so that
// no single compiler holds every instantiation of the bindings at once (lower peak memory).
#include "expose_online.hpp"

namespace ipilc_py {
void bind_online(py::module_& m) { expose_online(m); }
}  // namespace ipilc_py
