// One translation unit of ipilc._core (module.cpp calls it): expose_analysis.hpp compiled on its own, so that
// no single compiler holds every instantiation of the bindings at once (lower peak memory).
#include "expose_analysis.hpp"

namespace ipilc_py {
void bind_analysis(py::module_& m) { expose_analysis(m); }
}  // namespace ipilc_py
