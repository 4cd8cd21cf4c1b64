// _core.batch_map: the batch-to-batch map of the error, computed by the core's own controller
// (ipilc.analysis builds the convergence certificate from it).
#pragma once

#include "common.hpp"

namespace ipilc_py {

// Without noise, disturbance or faults, and from rest, a batch is linear in e_k = r(.,k) - y(.,k-1)
// over t = 1..T, and so is e_{k+1} = r(.,k+1) - y(.,k): e_{k+1} = W e_k (docs/tuning.md). Each row of
// E is run as e_k: the batch memory holds u(.,k-1) = y(.,k-1) = 0 and r(.,k) = [0, e_k] (the critical
// entries of r are e_k's, as the targets would be); the row of the result is e_{k+1}. So W comes
// from the step itself, never from the lifted plant (which overflows on unstable plants). Returns the
// map (rows) and each row's faults (then that row is not linear). GIL released.
inline py::dict batch_map(const Array<double>& a, const Array<double>& b, const Array<double>& Q,
                          const Array<double>& S, double gamma, const Array<long long>& times,
                          const std::string& reference, double lambda0, const Array<double>& plant_a,
                          const Array<double>& plant_b, const Array<double>& E) {
  expect(E, 2, "E");
  const Index rows = E.shape(0), T = E.shape(1);
  check_length(T);
  const ipilc::Carima<double> model = to_model(a, b), plant_model = to_model(plant_a, plant_b);
  raise_if(plant_model.check());
  const ipilc::Tuning<double> tuning = to_tuning(Q, S, gamma);
  Array<double> zeros(times.ndim() == 1 ? times.shape(0) : 0);
  std::fill(zeros.mutable_data(), zeros.mutable_data() + zeros.size(), 0.0);
  const TaskData<double> task(times, zeros, T);
  const ipilc::ReferenceMode mode = to_mode(reference);
  ipilc::Vector<double> y(T + 1), u(T), r = ipilc::Vector<double>::Zero(T + 1);
  Array<double> out({rows, T});
  py::array_t<Index> faults(rows);
  ipilc::Status status;
  {
    py::gil_scoped_release release;
    ipilc::Controller<double> ctl;
    ipilc::CarimaPlant<double> plant(plant_model);
    const ipilc::Batch<double> batch(y.data(), u.data(), r.data(), T);
    status = ctl.setup(model, tuning, task.task(), batch, mode, lambda0);
    for (Index i = 0; status == ipilc::Status::ok && i < rows; ++i) {
      y.setZero();
      u.setZero();
      r[0] = 0;
      r.tail(T) = Eigen::Map<const ipilc::Vector<double>>(E.data() + i * T, T);
      ctl.begin_batch();
      plant.reset();
      for (Index t = 0; t < T; ++t) plant.input(ctl.step(plant.output(0.0)));
      ctl.end_batch(plant.output(0.0));
      faults.mutable_data()[i] = ctl.faults();
      Eigen::Map<ipilc::Vector<double>>(out.mutable_data() + i * T, T) = r.tail(T) - y.tail(T);
    }
  }
  raise_if(status);
  py::dict d;
  d["map"] = out;
  d["faults"] = faults;
  return d;
}

inline void expose_analysis(py::module_& m) {
  m.def("batch_map", &batch_map, py::arg("a"), py::arg("b"), py::arg("Q"), py::arg("S"), py::arg("gamma"),
        py::arg("times"), py::arg("reference"), py::arg("lambda0"), py::arg("plant_a"), py::arg("plant_b"),
        py::arg("E"), "Each row e of E as e_k of one batch from rest; returns e_{k+1} = W e in each row.");
}

}  // namespace ipilc_py
