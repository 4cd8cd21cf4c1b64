// One translation unit of ipilc._core: _core.run (expose_run.hpp) and its double-precision run<double>.
// run<float> (float32=True) is compiled apart, in expose_run_float.cpp: the two in one unit take about
// twice the compiler memory of either (docs/getting-started.md, Build).
#include "common.hpp"

// The parameters of expose_run.hpp's run<Scalar>, which must stay the same there and in
// expose_run_float.cpp (if not, the build fails: run<float> becomes ambiguous or undefined).
#define IPILC_PY_RUN_PARAMETERS                                                                                        \
  const ipilc::Carima<double>&, const ipilc::Tuning<double>&, const TaskData<double>&, const ipilc::Settings<double>&, \
      const py::object&, Index, Index, const ipilc::Carima<double>&, const py::object&, const py::object&,             \
      const py::object&, const py::object&, const ConstraintsData<double>*, const ipilc::Actuator<double>*,            \
      const ipilc::RlsSettings<double>*, bool

namespace ipilc_py {
// Declared before expose_run.hpp defines it, so that run<float> is instantiated in expose_run_float.cpp only.
template <class Scalar>
py::dict run(IPILC_PY_RUN_PARAMETERS);
extern template py::dict run<float>(IPILC_PY_RUN_PARAMETERS);
}  // namespace ipilc_py
#undef IPILC_PY_RUN_PARAMETERS

#include "expose_run.hpp"

namespace ipilc_py {
void bind_run(py::module_& m) { expose_run(m); }
}  // namespace ipilc_py
