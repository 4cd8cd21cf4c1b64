// _core.gains: the gains the core computes once (eqs. 18-22, folded), for inspection from Python.
#pragma once

#include "common.hpp"

namespace ipilc_py {

inline py::dict gains(const ipilc::Carima<double>& model, const ipilc::Tuning<double>& tuning, Index limit) {
  check_length(limit);  // the batch length the gains are for
  ipilc::Gains<double> g;
  ipilc::Status status;
  {
    py::gil_scoped_release release;
    status = g.compute(model, tuning, limit);
  }
  raise_if(status);
  py::dict out;
  out["markov"] = ipilc::Vector<double>(g.g);
  out["k"] = MatrixX<double>(g.k);
  out["cy"] = MatrixX<double>(g.cy);
  out["cv"] = MatrixX<double>(g.cv);
  out["full_rank"] = g.full_rank;
  return out;
}

inline void expose_gains(py::module_& m) {
  m.def("gains", &gains, py::arg("model"), py::arg("tuning"), py::arg("limit"),
        "Gains::compute for horizon lengths 1..min(N, limit): markov, k, cy, cv (column h-1: N_t = h).");
}

}  // namespace ipilc_py
