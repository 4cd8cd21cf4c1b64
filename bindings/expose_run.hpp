// _core.run: the whole multi-iteration run in C++, GIL released, in double or (float32=True) float.
// run<double> is compiled in expose_run.cpp, run<float> in expose_run_float.cpp: the two in one unit
// take about twice the compiler memory of either (docs/getting-started.md, Build).
#pragma once

#include <algorithm>

#include "common.hpp"
#include "run_arrays.hpp"

namespace ipilc_py {

// _core.run's arguments as Python gives them (the core's types in double, arrays as objects), before
// run<Scalar> casts them into its precision. Null pointers and None: not given.
struct RunArgs {
  const ipilc::Carima<double>& model;
  const ipilc::Tuning<double>& tuning;
  const TaskData<double>& task;
  const ipilc::Settings<double>& settings;
  const py::object& initial_reference;
  Index iterations, keep;
  const ipilc::Carima<double>& plant;
  const py::object &disturbance, &noise, &u0, &y0;
  const ConstraintsData<double>* constraints;
  const ipilc::Actuator<double>* actuator;
  const ipilc::RlsSettings<double>* adapt;
  bool stop;
};

// The whole run of _core.run in one precision (defined below).
template <class Scalar>
py::dict run(const RunArgs& in);
extern template py::dict run<double>(const RunArgs&);  // expose_run.cpp
extern template py::dict run<float>(const RunArgs&);   // expose_run_float.cpp

// With adaptation: the settings, where the model of each batch goes (row k-1 of `models`: a1..an,
// b1..bm), and the counts.
template <class Scalar>
struct Adaptation {
  ipilc::RlsSettings<Scalar> settings;
  Scalar* models;
  Index unexcited = 0, rejected = 0, faulty = 0;
};

// What the setup of one run takes, in the precision of the run.
template <class Scalar>
struct RunSetup {
  const ipilc::Carima<Scalar>& model;
  const ipilc::Tuning<Scalar>& tuning;
  ipilc::Task<Scalar> task;
  ipilc::Batch<Scalar> batch;
  ipilc::Settings<Scalar> settings;
  const ipilc::Constraints<Scalar>* limits;  // null: none (the unbounded instantiation)
  Adaptation<Scalar>* adapt;                 // null: the model is fixed
};

// Setup and run for one instantiation (Instance, below), without the GIL; a failed setup raises.
// Adaptive with no RlsSettings is the Controller to the bit (adaptive.hpp), so one loop serves
// both; the observer records the model each batch uses.
template <class Scalar, class I>
void run_sized(const RunSetup<Scalar>& in, const ipilc::Carima<Scalar>& plant_model, Index iterations,
               const ipilc::Record<Scalar>& rec, const ipilc::RunOptions<Scalar>& options, Scalar& level) {
  ipilc::CarimaPlant<Scalar, I::n, I::m> plant(ipilc::Carima<Scalar, I::n, I::m>{plant_model.a, plant_model.b});
  const ipilc::Carima<Scalar, I::n, I::m> model{in.model.a, in.model.b};
  const ipilc::Tuning<Scalar, I::N, I::M> tuning{in.tuning.Q, in.tuning.S, in.tuning.gamma};
  Adaptation<Scalar>* adapt = in.adapt;
  py::gil_scoped_release release;  // reacquired for raise_if below
  ipilc::Adaptive<Scalar, I::n, I::m, I::N, I::M, I::template Limiter> ctl;
  const ipilc::Status status =
      ctl.setup(model, tuning, in.task, in.batch, in.settings, in.limits, adapt ? &adapt->settings : nullptr);
  if (status == ipilc::Status::ok) {
    const Index p = model.order_a() + model.order_b();
    ipilc::run(ctl, plant, iterations, rec, options, [&](Index k, const auto& c) {
      if (adapt) Eigen::Map<ipilc::Vector<Scalar>>(adapt->models + k * p, p) << c.model().a, c.model().b;
    });
  }
  level = ctl.level();
  if (adapt) {
    adapt->unexcited = ctl.unexcited();
    adapt->rejected = ctl.rejected();
    adapt->faulty = ctl.faulty();
  }
  py::gil_scoped_acquire acquire;
  raise_if(status);
}

// The instantiations a run may use: the paper's sizes <2,2,4,3> with a <2,2> plant, or Dynamic;
// with ipilc::QpLimiter only when some constraints are given, so the unconstrained controller
// stays the lean one. f(Instance<...>{}) is called with the one that fits.
template <int n_, int m_, int N_, int M_, template <class, int, int, int, int, int, int> class Limiter_>
struct Instance {
  static constexpr int n = n_, m = m_, N = N_, M = M_;
  template <class S, int a, int b, int c, int d, int e, int f>
  using Limiter = Limiter_<S, a, b, c, d, e, f>;
};

template <class F>
void dispatch(bool paper_sizes, bool bounded, F&& f) {
  constexpr int D = ipilc::Dynamic;
  if (paper_sizes && !bounded)
    f(Instance<2, 2, 4, 3, ipilc::NoLimiter>{});
  else if (paper_sizes)
    f(Instance<2, 2, 4, 3, ipilc::QpLimiter>{});
  else if (!bounded)
    f(Instance<D, D, D, D, ipilc::NoLimiter>{});
  else
    f(Instance<D, D, D, D, ipilc::QpLimiter>{});
}

// The whole run of _core.run in one precision. The core's types come in double (_core's classes)
// and are copied into Scalar; the arrays are cast by NumPy. initial_batch: (u0, y0) as iteration 0,
// or (None, None) for rest. noise: added to the measured output only (then "y_plant" holds the
// plant's own output). Returns the arrays of the batches run (with stop, up to the diverging one),
// and r(.,K+1) ("next_reference"); the batch memory after the last batch is the last kept row of y
// and u (with keep = 0, "memory_y" and "memory_u").
template <class Scalar>
py::dict run(const RunArgs& in) {
  const Index iterations = in.iterations, keep = in.keep;
  const bool stop = in.stop;
  const ipilc::Carima<Scalar> model = as<Scalar>(in.model), plant_model = as<Scalar>(in.plant);
  raise_if(plant_model.check());  // the plant is a simulator: only its own rules
  const ipilc::Tuning<Scalar> tuning = as<Scalar>(in.tuning);
  const TaskData<Scalar> task = in.task.template as<Scalar>();
  const Index T = task.T;
  check_length(T);
  raise_if(task.task().check());  // before anything is sized from T
  const auto r0 = in_precision<Scalar>(in.initial_reference, {T + 1}, "initial_reference");
  if (!r0) throw py::value_error("initial_reference must be an array of T+1 values");
  const RunFeed<Scalar> feed(iterations, keep, T, 1, task.task().s, in.disturbance, in.noise);
  const InitialBatch<Scalar> first(in.u0, in.y0, T);
  ipilc::Settings<Scalar> settings = as<Scalar>(in.settings);
  settings.start = first.start();
  const ConstraintsData<Scalar> bounds =
      in.constraints ? in.constraints->template as<Scalar>() : ConstraintsData<Scalar>{};
  const ipilc::Constraints<Scalar> limits = bounds.constraints();
  std::optional<ipilc::Actuator<Scalar>> actuator;
  if (in.actuator) {
    actuator = as<Scalar>(*in.actuator);
    raise_if(actuator->check());
  }
  std::optional<ipilc::RlsSettings<Scalar>> rls;
  if (in.adapt) rls = as<Scalar>(*in.adapt);

  Scalar level = 0;
  RunArrays<Scalar> arrays(iterations, keep, T, {1, 1}, true, bool(feed.noise), bool(actuator),
                           first.u0 ? first.u0->data() : nullptr, first.y0 ? first.y0->data() : nullptr, r0->data());
  const ipilc::Batch<Scalar> batch = arrays.batch();
  const ipilc::Record<Scalar> rec = arrays.record();
  std::optional<Adaptation<Scalar>> adapt;
  Array<Scalar> models({rls ? iterations : Index(0), model.order_a() + model.order_b()});
  if (rls) adapt.emplace(Adaptation<Scalar>{*rls, models.mutable_data()});
  ipilc::RunOptions<Scalar> options = feed.options(stop);
  options.actuator = actuator ? &*actuator : nullptr;
  const bool paper_sizes = model.order_a() == 2 && model.order_b() == 2 && tuning.Q.rows() == 4 &&
                           tuning.Q.cols() == 4 && tuning.S.cols() == 3 && tuning.S.rows() == 3 &&
                           plant_model.order_a() == 2 && plant_model.order_b() == 2 &&
                           !limits.outputs();  // (output limits: the dynamic instantiation, QpLimiter's room)
  const bool bounded = limits.any();
  const RunSetup<Scalar> setup{
      model, tuning, task.task(), batch, settings, bounded ? &limits : nullptr, adapt ? &*adapt : nullptr};
  dispatch(paper_sizes, bounded, [&](auto instance) {
    run_sized<Scalar, decltype(instance)>(setup, plant_model, iterations, rec, options, level);
  });
  py::dict out = arrays.results(stop, level);
  if (adapt) {
    out["models"] = arrays.batches(models, stop);
    out["unexcited"] = adapt->unexcited;
    out["rejected"] = adapt->rejected;
    out["faulty"] = adapt->faulty;
  }
  return out;
}

inline void expose_run(py::module_& m) {
  m.def(
      "run",
      [](const ipilc::Carima<double>& model, const ipilc::Tuning<double>& tuning, const TaskData<double>& task,
         const ipilc::Settings<double>& settings, const py::object& initial_reference, Index iterations, Index keep,
         const ipilc::Carima<double>& plant, const py::object& disturbance, const py::object& noise,
         const py::object& u0, const py::object& y0, const ConstraintsData<double>* constraints,
         const ipilc::Actuator<double>* actuator, const ipilc::RlsSettings<double>* adapt, bool stop, bool float32) {
        const RunArgs in{model,       tuning, task, settings, initial_reference, iterations, keep,  plant,
                         disturbance, noise,  u0,   y0,       constraints,       actuator,   adapt, stop};
        return float32 ? run<float>(in) : run<double>(in);
      },
      py::arg("model"), py::arg("tuning"), py::arg("task"), py::arg("settings"), py::kw_only(),
      py::arg("initial_reference"), py::arg("iterations"), py::arg("keep"), py::arg("plant"),
      py::arg("disturbance") = py::none(), py::arg("noise") = py::none(), py::arg("u0") = py::none(),
      py::arg("y0") = py::none(), py::arg("constraints") = py::none(), py::arg("actuator") = py::none(),
      py::arg("adapt") = py::none(), py::arg("stop") = false, py::arg("float32") = false,
      "Run `iterations` batches of IPILC against a CARIMA plant (float32: in single precision); returns a dict "
      "of arrays.");
}

}  // namespace ipilc_py
