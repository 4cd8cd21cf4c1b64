// _core.run / run_float32: the whole multi-iteration run in C++, GIL released.
#pragma once

#include <algorithm>

#include "common.hpp"

namespace ipilc_py {

// With adaptation: the model of each batch (row k-1 of `models`: a1..an, b1..bm) and the two counts.
template <class Scalar>
struct Adaptation {
  ipilc::RlsSettings<Scalar> settings;
  Scalar* models;
  Index unexcited = 0, rejected = 0, faulty = 0;
};

// Setup and loop for one instantiation: sizes fixed (<2,2,4,3> with a <2,2> plant, the paper's) or
// Dynamic. The setup (checks and gains) and the run go without the GIL; a failed setup raises.
// Adaptive runs go batch by batch, to record the model each batch used.
// Bounded: instantiated with room for constraints (only when some are given: the unconstrained
// controller stays the lean one).
template <class Scalar, int n, int m, int N, int M, int pn, int pm, bool Bounded>
void run_sized(const ipilc::Carima<Scalar>& model, const ipilc::Tuning<Scalar>& tuning,
               const ipilc::Carima<Scalar>& plant_model, const ipilc::Task<Scalar>& task,
               const ipilc::Batch<Scalar>& batch, ipilc::ReferenceMode mode, Scalar lambda0, ipilc::Start start,
               Index iterations, const Scalar* w, const Scalar* noise, const ipilc::Record<Scalar>& rec,
               Adaptation<Scalar>* adapt, Scalar divergence, bool stop, Scalar& level,
               const ipilc::Constraints<Scalar>* limits, const ipilc::Actuator<Scalar>* actuator) {
  ipilc::CarimaPlant<Scalar, pn, pm> plant(ipilc::Carima<Scalar, pn, pm>{plant_model.a, plant_model.b});
  const ipilc::Carima<Scalar, n, m> mdl{model.a, model.b};
  const ipilc::Tuning<Scalar, N, M> tun{tuning.Q, tuning.S, tuning.gamma};
  ipilc::Status status;
  py::gil_scoped_release release;  // reacquired for raise_if below
  if (!adapt) {
    ipilc::Controller<Scalar, n, m, N, M, Bounded> ctl;
    status = ctl.setup(mdl, tun, task, batch, mode, lambda0, start, limits);
    if (status == ipilc::Status::ok) status = ctl.guard(divergence);
    if (status == ipilc::Status::ok) ipilc::run(ctl, plant, iterations, w, rec, noise, stop, actuator);
    level = ctl.level();
  } else {
    ipilc::Adaptive<Scalar, n, m, N, M, Bounded> ctl;
    status = ctl.setup(mdl, tun, task, batch, mode, lambda0, start, &adapt->settings, limits);
    if (status == ipilc::Status::ok) status = ctl.guard(divergence);
    const Index T = task.T, p = model.order_a() + model.order_b();
    *rec.diverged_at = 0;
    for (Index k = 0; status == ipilc::Status::ok && k < iterations; ++k) {
      Eigen::Map<ipilc::Vector<Scalar>>(adapt->models + k * p, p) << ctl.model().a, ctl.model().b;
      const Index row = ipilc::kept_row(k, iterations, rec.keep, stop);
      const auto at = [&](Scalar* x, Index width) { return row >= 0 && x ? x + row * width : nullptr; };
      const ipilc::Record<Scalar> one{rec.errors + k,       rec.faults + k,        at(rec.y, T + 1), at(rec.u, T),
                                      at(rec.r, T + 1),     row >= 0 ? 1 : 0,      at(rec.y_plant, T + 1),
                                      nullptr,              at(rec.u_plant, T),    rec.relaxed + k};
      ipilc::run(ctl, plant, 1, w ? w + k * (T + 1) : w, one, noise ? noise + k * (T + 1) : noise, false, actuator);
      if (ctl.batch_status() == ipilc::Status::diverging) {
        if (*rec.diverged_at == 0) *rec.diverged_at = k + 1;
        if (stop) break;
      }
    }
    level = ctl.level();
    adapt->unexcited = ctl.unexcited();
    adapt->rejected = ctl.rejected();
    adapt->faulty = ctl.faulty();
  }
  py::gil_scoped_acquire acquire;
  raise_if(status);
}

// initial_batch: (u0, y0) as iteration 0, or (None, None) for rest. noise: added to the measured
// output only (then "y_plant" holds the plant's own output). Returns the arrays of the kept
// iterations, and r(.,K+1) ("next_reference"); the batch memory after the last one is the last
// kept row of y and u (with keep = 0, "memory_y" and "memory_u").
template <class Scalar>
py::dict run(const Array<Scalar>& a, const Array<Scalar>& b, const Array<Scalar>& Q, const Array<Scalar>& S,
             Scalar gamma, const Array<long long>& times, const Array<Scalar>& values, const Array<Scalar>& r0,
             const std::string& reference, Scalar lambda0, Index iterations, const Array<Scalar>& plant_a,
             const Array<Scalar>& plant_b, const py::object& w_in, const py::object& noise_in,
             const py::object& u0_in, const py::object& y0_in, Index keep, const py::object& adapt_in,
             Scalar divergence, bool stop, const py::tuple& bounds, const py::object& actuator_in) {
  const ipilc::Carima<Scalar> model = to_model(a, b), plant_model = to_model(plant_a, plant_b);
  raise_if(plant_model.check());  // the plant is a simulator: only its own rules
  const ipilc::Tuning<Scalar> tuning = to_tuning(Q, S, gamma);
  expect(r0, 1, "initial_reference");
  const Index T = r0.shape(0) - 1;
  check_length(T);
  const TaskData<Scalar> task(times, values, T);
  raise_if(task.task().check());  // before anything is sized from T
  const ipilc::ReferenceMode mode = to_mode(reference);
  if (iterations < 1) throw py::value_error("iterations must be >= 1");
  if (keep < 0 || keep > iterations) throw py::value_error("keep must lie in 0..iterations");
  const Index s = task.task().s;
  const auto w = optional_array<Scalar>(w_in, {iterations, T + 1}, "disturbance");
  if (w) raise_if(ipilc::check_range(ipilc::Status::disturbance, w->data(), w->size(), s));
  const auto noise = optional_array<Scalar>(noise_in, {iterations, T + 1}, "noise");
  if (noise) raise_if(ipilc::check_range(ipilc::Status::noise, noise->data(), noise->size(), s));
  const InitialBatch<Scalar> first(u0_in, y0_in, T);
  const ConstraintsData<Scalar> bounds_data(bounds);
  const ipilc::Constraints<Scalar> limits = bounds_data.constraints();
  const auto actuator = to_actuator<Scalar>(actuator_in);

  Array<Scalar> errors(iterations), y({keep, T + 1}), u({keep, T}), r({keep, T + 1});
  std::optional<Array<Scalar>> y_plant;
  if (noise) y_plant.emplace(std::vector<py::ssize_t>{keep, T + 1});
  std::optional<Array<Scalar>> u_plant;
  if (actuator) u_plant.emplace(std::vector<py::ssize_t>{keep, T});
  py::array_t<Index> faults(iterations), relaxed(iterations);
  Index diverged_at = 0;
  Scalar level = 0;
  // The batch memory: y and u live in the last kept row of the outputs (where run() leaves the last
  // iteration anyway), so a long batch touches no extra buffer; r needs its own (updated in place).
  ipilc::Vector<Scalar> ys, us;
  if (keep == 0) {
    ys.resize(T + 1);
    us.resize(T);
  }
  Scalar* yb = keep ? y.mutable_data() + (keep - 1) * (T + 1) : ys.data();
  Scalar* ub = keep ? u.mutable_data() + (keep - 1) * T : us.data();
  if (first.u0) {  // iteration 0 as the plant ran it; Controller::setup checks it (Start::memory)
    std::copy(first.y0->data(), first.y0->data() + T + 1, yb);
    std::copy(first.u0->data(), first.u0->data() + T, ub);
  }
  ipilc::Vector<Scalar> rs = Eigen::Map<const ipilc::Vector<Scalar>>(r0.data(), T + 1);
  ipilc::Batch<Scalar> batch(yb, ub, rs.data(), T);
  const ipilc::Record<Scalar> rec{errors.mutable_data(), faults.mutable_data(), y.mutable_data(),
                                  u.mutable_data(),      r.mutable_data(),      keep,
                                  y_plant ? y_plant->mutable_data() : nullptr, &diverged_at,
                                  u_plant ? u_plant->mutable_data() : nullptr, relaxed.mutable_data()};
  const auto rls = to_rls<Scalar>(adapt_in);
  std::optional<Adaptation<Scalar>> adapt;
  Array<Scalar> models({rls ? iterations : Index(0), model.order_a() + model.order_b()});
  if (rls) adapt.emplace(Adaptation<Scalar>{*rls, models.mutable_data()});
  const Scalar* wp = w ? w->data() : nullptr;
  const Scalar* np = noise ? noise->data() : nullptr;
  const ipilc::Start start = first.start();
  constexpr int D = ipilc::Dynamic;
  const bool paper_sizes = model.order_a() == 2 && model.order_b() == 2 && tuning.Q.rows() == 4 &&
                           tuning.Q.cols() == 4 && tuning.S.cols() == 3 &&
                           tuning.S.rows() == 3 && plant_model.order_a() == 2 && plant_model.order_b() == 2;
  Adaptation<Scalar>* ad = adapt ? &*adapt : nullptr;
  const ipilc::Actuator<Scalar>* act = actuator ? &*actuator : nullptr;
  const bool bounded = limits.any();
  if (paper_sizes && !bounded)
    run_sized<Scalar, 2, 2, 4, 3, 2, 2, false>(model, tuning, plant_model, task.task(), batch, mode, lambda0, start,
                                               iterations, wp, np, rec, ad, divergence, stop, level, nullptr, act);
  else if (paper_sizes)
    run_sized<Scalar, 2, 2, 4, 3, 2, 2, true>(model, tuning, plant_model, task.task(), batch, mode, lambda0, start,
                                              iterations, wp, np, rec, ad, divergence, stop, level, &limits, act);
  else if (!bounded)
    run_sized<Scalar, D, D, D, D, D, D, false>(model, tuning, plant_model, task.task(), batch, mode, lambda0, start,
                                               iterations, wp, np, rec, ad, divergence, stop, level, nullptr, act);
  else
    run_sized<Scalar, D, D, D, D, D, D, true>(model, tuning, plant_model, task.task(), batch, mode, lambda0, start,
                                              iterations, wp, np, rec, ad, divergence, stop, level, &limits, act);
  py::dict out;
  out["errors"] = errors;
  out["faults"] = faults;
  out["relaxed"] = relaxed;
  if (u_plant) out["u_plant"] = *u_plant;  // the input the actuator applied (u: the batch memory)
  out["diverged_at"] = diverged_at;  // with stop, the run ended there: later rows were not run
  out["level"] = level;
  out["y"] = y;
  out["u"] = u;
  out["reference"] = r;
  if (y_plant) out["y_plant"] = *y_plant;
  if (keep == 0) {  // else the memory is the last kept row of y and u
    out["memory_y"] = std::move(ys);
    out["memory_u"] = std::move(us);
  }
  out["next_reference"] = std::move(rs);  // moved into NumPy's ownership, not copied
  if (adapt) {
    out["models"] = models;
    out["unexcited"] = adapt->unexcited;
    out["rejected"] = adapt->rejected;
    out["faulty"] = adapt->faulty;
  }
  return out;
}

template <class Scalar>
void expose_run(py::module_& m, const char* name) {
  m.def(name, &run<Scalar>, py::arg("a"), py::arg("b"), py::arg("Q"), py::arg("S"), py::arg("gamma"),
        py::arg("times"), py::arg("values"), py::arg("initial_reference"), py::arg("reference"), py::arg("lambda0"),
        py::arg("iterations"), py::arg("plant_a"), py::arg("plant_b"), py::arg("disturbance"), py::arg("noise"),
        py::arg("u0"), py::arg("y0"), py::arg("keep"), py::arg("adapt"), py::arg("divergence"), py::arg("stop"),
        py::arg("bounds"), py::arg("actuator"),
        "Run `iterations` batches of IPILC against a CARIMA plant; returns a dict of arrays.");
}

}  // namespace ipilc_py
