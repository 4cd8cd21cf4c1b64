// _core.run / run_float32: the whole multi-iteration run in C++, GIL released.
#pragma once

#include "common.hpp"

namespace ipilc_py {

// The loop itself, for one instantiation: sizes fixed (<2,2,4,3> with a <2,2> plant, the paper's) or
// Dynamic. Gains are computed before the GIL is released, so that a bad tuning raises.
template <class Scalar, int n, int m, int N, int M, int pn, int pm>
void run_sized(const ipilc::Carima<Scalar>& model, const ipilc::Tuning<Scalar>& tuning,
               const ipilc::Carima<Scalar>& plant_model, const ipilc::Batch<Scalar>& batch, Scalar lambda0,
               Index iterations, const Scalar* w, const ipilc::Record<Scalar>& rec) {
  ipilc::Gains<Scalar, n, m, N, M> gains;
  raise_if(gains.compute(ipilc::Carima<Scalar, n, m>{model.a, model.b}, ipilc::Tuning<Scalar, N, M>{tuning.Q, tuning.S}),
           "tuning");
  ipilc::Controller<Scalar, n, m, N, M> ctl(gains, batch, lambda0);
  ipilc::CarimaPlant<Scalar, pn, pm> plant(ipilc::Carima<Scalar, pn, pm>{plant_model.a, plant_model.b});
  py::gil_scoped_release release;
  ipilc::run(ctl, plant, iterations, w, rec);
}

template <class Scalar>
py::dict run(const Array<Scalar>& a, const Array<Scalar>& b, const Array<Scalar>& Q, const Array<Scalar>& S,
             const Array<long long>& times_in, const Array<Scalar>& r0, Scalar lambda0, Index iterations,
             const Array<Scalar>& plant_a, const Array<Scalar>& plant_b, const py::object& w_in, Index keep) {
  const ipilc::Carima<Scalar> model = to_model(a, b, "model");
  const ipilc::Tuning<Scalar> tuning{to_matrix(Q, "Q"), to_matrix(S, "S")};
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
  // The batch memory: y and u live in the last kept row of the outputs (where run() leaves the last
  // iteration anyway), so a long batch touches no extra buffer; r needs its own (updated in place).
  ipilc::Vector<Scalar> ys, us;
  if (keep == 0) {
    ys.resize(T + 1);
    us.resize(T);
  }
  Scalar* yb = keep ? y.mutable_data() + (keep - 1) * (T + 1) : ys.data();
  Scalar* ub = keep ? u.mutable_data() + (keep - 1) * T : us.data();
  ipilc::Vector<Scalar> rs = Eigen::Map<const ipilc::Vector<Scalar>>(r0.data(), T + 1);
  ipilc::Batch<Scalar> batch(yb, ub, rs.data(), T, times.data(), Index(times.size()));
  raise_if(batch.check(), "task");
  batch.reset();  // iteration 0
  const ipilc::Record<Scalar> rec{errors.mutable_data(), faults.mutable_data(), y.mutable_data(),
                                  u.mutable_data(), r.mutable_data(), keep};
  const Scalar* wp = w_in.is_none() ? nullptr : w.data();
  constexpr int D = ipilc::Dynamic;
  const bool paper_sizes = model.order_a() == 2 && model.order_b() == 2 && tuning.Q.rows() == 4 &&
                           tuning.Q.cols() == 4 && tuning.S.cols() == 3 &&
                           tuning.S.rows() == 3 && plant_model.order_a() == 2 && plant_model.order_b() == 2;
  if (paper_sizes)
    run_sized<Scalar, 2, 2, 4, 3, 2, 2>(model, tuning, plant_model, batch, lambda0, iterations, wp, rec);
  else
    run_sized<Scalar, D, D, D, D, D, D>(model, tuning, plant_model, batch, lambda0, iterations, wp, rec);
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
