// One translation unit of ipilc._core: the single-precision run<float> of expose_run.hpp (_core.run
// with float32=True), compiled apart from run<double> (expose_run.cpp): the two in one unit take about
// twice the compiler memory of either (docs/getting-started.md, Build).
#include "common.hpp"

// The parameters of expose_run.hpp's run<Scalar>, as in expose_run.cpp.
#define IPILC_PY_RUN_PARAMETERS                                                                                        \
  const ipilc::Carima<double>&, const ipilc::Tuning<double>&, const TaskData<double>&, const ipilc::Settings<double>&, \
      const py::object&, Index, Index, const ipilc::Carima<double>&, const py::object&, const py::object&,             \
      const py::object&, const py::object&, const ConstraintsData<double>*, const ipilc::Actuator<double>*,            \
      const ipilc::RlsSettings<double>*, bool

namespace ipilc_py {
// Declared before expose_run.hpp defines it, so that run<double> (named by expose_run there) is not
// instantiated here too.
template <class Scalar>
py::dict run(IPILC_PY_RUN_PARAMETERS);
extern template py::dict run<double>(IPILC_PY_RUN_PARAMETERS);
}  // namespace ipilc_py

#include "expose_run.hpp"

namespace ipilc_py {
template py::dict run<float>(IPILC_PY_RUN_PARAMETERS);
}  // namespace ipilc_py
#undef IPILC_PY_RUN_PARAMETERS
