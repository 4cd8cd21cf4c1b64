// _core.run / run_float32: the whole multi-iteration run in C++, GIL released.
#pragma once

#include "common.hpp"

namespace ipilc_py {

template <class Scalar>
py::dict run(const Array<Scalar>& a, const Array<Scalar>& b, const Array<Scalar>& Q, const Array<Scalar>& S,
             const Array<long long>& times_in, const Array<Scalar>& r0, Scalar lambda0, Index iterations,
             const Array<Scalar>& plant_a, const Array<Scalar>& plant_b, const py::object& w_in, Index keep) {
  const ipilc::Gains<Scalar> gains = to_gains(a, b, Q, S);
  const ipilc::Carima<Scalar> plant_model = to_model(plant_a, plant_b, "plant");
  const std::vector<int> times = to_times(times_in);
  expect(r0, 1, "initial_reference");
  const Index T = batch_length(r0.shape(0));
  if (iterations < 1) throw py::value_error("iterations must be >= 1");
  if (keep < 0 || keep > iterations) throw py::value_error("keep must lie in 0..iterations");
  raise_if(ipilc::Controller<Scalar>::check_lambda0(lambda0), "lambda0");
  Array<Scalar> w;
  if (!w_in.is_none()) {
    w = Array<Scalar>::ensure(w_in);
    if (!w) throw py::value_error("disturbance must be a numeric array or None");
    expect(w, 2, "disturbance");
    if (w.shape(0) != iterations || w.shape(1) != T + 1)
      throw py::value_error("disturbance must have shape (iterations, T+1)");
  }

  Array<Scalar> errors(iterations), y({keep, T + 1}), u({keep, T}), r({keep, T + 1});
  py::array_t<Index> faults(iterations);
  ipilc::Vector<Scalar> ys = ipilc::Vector<Scalar>::Zero(T + 1), us = ipilc::Vector<Scalar>::Zero(T);
  ipilc::Vector<Scalar> rs = Eigen::Map<const ipilc::Vector<Scalar>>(r0.data(), T + 1);
  ipilc::Batch<Scalar> batch(ys.data(), us.data(), rs.data(), T, times.data(), Index(times.size()));
  raise_if(batch.check(), "task");
  ipilc::Controller<Scalar> ctl(gains, batch, lambda0);
  ipilc::CarimaPlant<Scalar> plant(plant_model);
  const ipilc::Record<Scalar> rec{errors.mutable_data(), faults.mutable_data(), y.mutable_data(),
                                  u.mutable_data(), r.mutable_data(), keep};
  const Scalar* wp = w_in.is_none() ? nullptr : w.data();
  {
    py::gil_scoped_release release;
    ipilc::run(ctl, plant, iterations, wp, rec);
  }
  py::dict out;
  out["errors"] = errors;
  out["faults"] = faults;
  out["y"] = y;
  out["u"] = u;
  out["reference"] = r;
  return out;
}

template <class Scalar>
void expose_run(py::module_& m, const char* name) {
  m.def(name, &run<Scalar>, py::arg("a"), py::arg("b"), py::arg("Q"), py::arg("S"), py::arg("times"),
        py::arg("initial_reference"), py::arg("lambda0"), py::arg("iterations"), py::arg("plant_a"),
        py::arg("plant_b"), py::arg("disturbance"), py::arg("keep"),
        "Run `iterations` batches of IPILC against a CARIMA plant; returns a dict of arrays.");
}

}  // namespace ipilc_py
