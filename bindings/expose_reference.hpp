// _core.initial_reference and _core.paper_cases: the C++ definitions, read from Python.
#pragma once

#include "common.hpp"
#include "ipilc/detail/paper_cases.hpp"

namespace ipilc_py {

inline ipilc::Vector<double> initial_reference(const std::string& mode, const Array<long long>& times,
                                               const Array<double>& values, Index T, double start) {
  check_length(T);
  const TaskData<double> task(times, values, T);
  raise_if(task.task().check());
  ipilc::InitialReference kind;
  if (mode == "smooth")
    kind = ipilc::InitialReference::smooth;
  else if (mode == "linear")
    kind = ipilc::InitialReference::linear;
  else if (mode == "zero")
    kind = ipilc::InitialReference::zero;
  else
    throw py::value_error("initial_reference must be 'smooth', 'linear', 'zero' or an array");
  ipilc::Vector<double> r(T + 1);
  ipilc::initial_reference(kind, task.task(), r, start);
  return r;
}

inline void expose_reference(py::module_& m) {
  m.def("initial_reference", &initial_reference, py::arg("mode"), py::arg("times"), py::arg("values"), py::arg("T"),
        py::arg("start") = 0.0, "The initial reference r(0..T) through (0, start) and the critical points.");
  py::list cases;
  for (const ipilc::PaperCase& c : ipilc::paper_cases) {
    py::dict d;
    d["name"] = c.name;
    d["a"] = py::make_tuple(c.a[0], c.a[1]);
    d["b"] = py::make_tuple(c.b[0], c.b[1]);
    d["times"] = py::make_tuple(c.times[0], c.times[1], c.times[2], c.times[3]);
    d["values"] = py::make_tuple(c.values[0], c.values[1], c.values[2], c.values[3]);
    d["T"] = c.T;
    d["N"] = c.N;
    d["M"] = c.M;
    d["Q"] = c.Q;
    d["S"] = c.S;
    d["lambda0"] = c.lambda0;
    cases.append(d);
  }
  m.attr("paper_cases") = cases;
}

}  // namespace ipilc_py
