// _core.batch_map: the batch-to-batch map of the error, computed by the core's own controller
// (ipilc.analysis builds the convergence certificate from it).
#pragma once

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "common.hpp"

namespace ipilc_py {

// Each row of E as e_k of one batch from rest (ipilc::map_batch): the row of the result is
// e_{k+1} = W e_k, and the row of "inputs" the increment U e_k. Returns both and each row's faults. The task's targets
// play no part (the reference carries e_k), GIL released.
inline py::dict batch_map(const ipilc::Carima<double>& model, const ipilc::Tuning<double>& tuning,
                          const TaskData<double>& task_in, const ipilc::Settings<double>& settings,
                          const ipilc::Carima<double>& plant_model, const Array<double>& E) {
  expect(E, 2, "E");
  const Index rows = E.shape(0), T = E.shape(1);
  check_length(T);
  raise_if(plant_model.check());
  if (task_in.T != T) throw py::value_error("E must have T columns, the task's T");
  TaskData<double> task = task_in;
  task.values.setZero();  // the reference carries e_k
  ipilc::Vector<double> y(T + 1), u(T), r = ipilc::Vector<double>::Zero(T + 1);
  Array<double> out({rows, T}), inputs({rows, T});
  py::array_t<Index> faults(rows);
  ipilc::Status status;
  {
    py::gil_scoped_release release;
    ipilc::Controller<double> ctl;
    ipilc::CarimaPlant<double> plant(plant_model);
    ipilc::Settings<double> s = settings;
    s.start = ipilc::Start::rest;
    status = ctl.setup(model, tuning, task.task(), ipilc::Batch<double>(y.data(), u.data(), r.data(), T), s);
    for (Index i = 0; status == ipilc::Status::ok && i < rows; ++i)
      faults.mutable_data()[i] =
          ipilc::map_batch(ctl, plant, E.data() + i * T, out.mutable_data() + i * T, inputs.mutable_data() + i * T);
  }
  raise_if(status);
  py::dict d;
  d["map"] = out;
  d["inputs"] = inputs;
  d["faults"] = faults;
  return d;
}

inline void expose_analysis(py::module_& m) {
  m.def("batch_map", &batch_map, py::arg("model"), py::arg("tuning"), py::arg("task"), py::arg("settings"),
        py::arg("plant"), py::arg("E"),
        "Each row e of E as e_k of one batch from rest; returns e_{k+1} = W e in each row.");
}

}  // namespace ipilc_py
