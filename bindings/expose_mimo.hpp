// _core's multivariable layer (docs/mimo.md): CarimaMimo, run_mimo, gains_mimo and the
// Wood-Berry case. The controller is ipilc::Controller with ny, nu Dynamic; a SISO model goes through _core.run.
#pragma once

#include "common.hpp"
#include "run_arrays.hpp"
#include "ipilc/detail/wood_berry.hpp"

namespace ipilc_py {

// _core.run_mimo in one precision: as _core.run without an actuator; the arrays time-major, y
// (keep, T+1, ny), u (keep, T, nu), reference (keep, T+1, ny). constraints: the input bounds, each
// 1, nu or T nu values (time-major), with ipilc::QpLimiter; none: the lean controller. adapt: the
// model estimated between batches (ipilc::Adaptive), each batch's model in models_a (K, n ny, ny)
// and models_b (K, m ny, nu), stacked blocks as CarimaMimo's.
template <class Scalar>
py::dict run_mimo(const MimoModel& model_d, const ipilc::Tuning<double>& tuning_d, const TaskData<double>& task_d,
                  const ipilc::Settings<double>& settings_d, const py::object& initial_reference, Index iterations,
                  Index keep, const MimoModel& plant_d, const py::object& disturbance, const py::object& noise,
                  const py::object& u0_in, const py::object& y0_in, const py::object& lambda0s_in,
                  const ConstraintsData<double>* constraints, const ipilc::RlsSettings<double>* adapt, bool stop) {
  using Model = ipilc::Carima<Scalar, D, D, D, D>;
  const Model model{model_d.a.cast<Scalar>(), model_d.b.cast<Scalar>()};
  const Model plant_model{plant_d.a.cast<Scalar>(), plant_d.b.cast<Scalar>()};
  raise_if(plant_model.check());
  raise_if(model.check());
  const Index p = model.outputs(), q = model.inputs();
  if (plant_model.outputs() != p || plant_model.inputs() != q) raise_if(ipilc::Status::channels);
  const ipilc::Tuning<Scalar, D, D, D, D> tuning{tuning_d.Q.cast<Scalar>(), tuning_d.S.cast<Scalar>(),
                                                 Scalar(tuning_d.gamma)};
  const TaskData<Scalar> task = task_d.template as<Scalar>();
  const Index T = task.T;
  check_length(T);
  raise_if(task.task().check());
  if (task.ny != p) raise_if(ipilc::Status::channels);
  const RunFeed<Scalar> feed(iterations, keep, T, p, task.task().s, disturbance, noise);
  const Array<Scalar> r0 = shaped<Scalar>(initial_reference, {(T + 1) * p}, "initial_reference");
  const auto u0 = in_precision<Scalar>(u0_in, {T * q}, "initial_batch u0");
  const auto y0 = in_precision<Scalar>(y0_in, {(T + 1) * p}, "initial_batch y0");
  if (bool(u0) != bool(y0)) throw py::value_error("initial_batch needs both u0 and y0");
  const auto lambdas = in_precision<Scalar>(lambda0s_in, {p}, "lambda0");
  ipilc::Settings<Scalar> settings{settings_d.reference,      Scalar(settings_d.lambda0),
                                   settings_d.start,          Scalar(settings_d.divergence),
                                   settings_d.window,         Scalar(settings_d.tolerance),
                                   Scalar(settings_d.growth), lambdas ? lambdas->data() : nullptr};
  settings.start = u0 ? ipilc::Start::memory : ipilc::Start::rest;
  const ConstraintsData<Scalar> bounds = constraints ? constraints->template as<Scalar>() : ConstraintsData<Scalar>{};
  const ipilc::Constraints<Scalar> limits = bounds.constraints();
  std::optional<ipilc::RlsSettings<Scalar>> rls;
  if (adapt) rls = as<Scalar>(*adapt);
  const Index na = model.order_a() * p, nb = model.order_b() * p, K_models = rls ? iterations : 0;
  Array<Scalar> models_a({K_models, na, p}), models_b({K_models, nb, q});
  Index unexcited = 0, rejected = 0, faulty = 0;

  RunArrays<Scalar> arrays(iterations, keep, T, {p, q}, false, bool(feed.noise), false, u0 ? u0->data() : nullptr,
                           y0 ? y0->data() : nullptr, r0.data());
  const ipilc::Batch<Scalar> batch = arrays.batch();
  const ipilc::Record<Scalar> rec = arrays.record();
  const ipilc::RunOptions<Scalar> options = feed.options(stop);
  Scalar level = 0;
  ipilc::Status status;
  const auto go = [&](auto& ctl) {
    py::gil_scoped_release release;
    ipilc::CarimaPlant<Scalar, D, D, D, D> plant(plant_model);
    status =
        ctl.setup(model, tuning, task.task(), batch, settings, limits.any() ? &limits : nullptr, rls ? &*rls : nullptr);
    Scalar *ma = models_a.mutable_data(), *mb = models_b.mutable_data();
    if (status == ipilc::Status::ok)
      status = ipilc::run(ctl, plant, iterations, rec, options, [&](Index k, const auto& c) {
        if (!rls) return;  // the model batch k+1 uses, row-major as the arrays are
        for (Index i = 0; i < na; ++i)
          for (Index j = 0; j < p; ++j) ma[(k * na + i) * p + j] = c.model().a(i, j);
        for (Index i = 0; i < nb; ++i)
          for (Index j = 0; j < q; ++j) mb[(k * nb + i) * q + j] = c.model().b(i, j);
      });
    level = ctl.level();
    unexcited = ctl.unexcited();
    rejected = ctl.rejected();
    faulty = ctl.faulty();
  };
  if (limits.any()) {  // the QpLimiter's workspace only where bounds are given
    MimoAdaptive<Scalar, ipilc::QpLimiter> ctl;
    go(ctl);
  } else {
    MimoAdaptive<Scalar> ctl;
    go(ctl);
  }
  raise_if(status);
  py::dict out = arrays.results(stop, level);
  if (rls) {
    out["models_a"] = arrays.batches(models_a, stop);
    out["models_b"] = arrays.batches(models_b, stop);
    out["unexcited"] = unexcited;
    out["rejected"] = rejected;
    out["faulty"] = faulty;
  }
  return out;
}

// The named case's model (gains and dead-time changes of a robustness plant) and its task.
inline py::dict wood_berry(const py::object& gains_in, const py::object& delays_in) {
  double gains[2][2] = {{1, 1}, {1, 1}};
  int delays[2][2] = {{0, 0}, {0, 0}};
  if (!gains_in.is_none()) {
    const Array<double> g = shaped<double>(gains_in, {2, 2}, "gains");
    for (int k = 0; k < 4; ++k) gains[k / 2][k % 2] = g.data()[k];
  }
  if (!delays_in.is_none()) {
    const auto d = Array<long long>::ensure(delays_in);
    if (!d || d.ndim() != 2 || d.shape(0) != 2 || d.shape(1) != 2)
      throw py::value_error("delays must have shape (2, 2)");
    for (int k = 0; k < 4; ++k) {
      delays[k / 2][k % 2] = int(d.data()[k]);
      if (ipilc::WoodBerry::dead[k / 2][k % 2] + delays[k / 2][k % 2] < 0)
        throw py::value_error("delays: a dead time would be negative");
    }
  }
  const MimoModel plant = ipilc::wood_berry_model<double>(gains, delays);
  const MimoModel model = ipilc::wood_berry_first_order<double>();
  using WB = ipilc::WoodBerry;
  py::dict out;
  out["a"] = MatrixX<double>(model.a);  // the controller's model: one time constant per row
  out["b"] = MatrixX<double>(model.b);
  out["plant_a"] = MatrixX<double>(plant.a);  // the column, exact, over one denominator per row
  out["plant_b"] = MatrixX<double>(plant.b);
  out["times"] = py::array_t<int>(WB::s, WB::times);
  out["outputs"] = py::array_t<int>(WB::s, WB::outputs);
  out["values"] = py::array_t<double>(WB::s, WB::values);
  out["T"] = WB::T;
  out["dt"] = WB::dt;
  out["N"] = WB::N;
  out["M"] = WB::M;
  out["Q"] = WB::Q;
  out["S"] = WB::S;
  out["lambda0"] = WB::lambda0;
  double lo[2], hi[2];
  ipilc::wood_berry_box(lo, hi);  // the research code's input bounds
  out["box"] = py::make_tuple(py::array_t<double>(2, lo), py::array_t<double>(2, hi));
  return out;
}

inline void expose_mimo(py::module_& m) {
  py::class_<MimoModel>(m, "CarimaMimo",
                        "ipilc::Carima with ny outputs and nu inputs: a = [A_1; ..; A_n] ((n ny) x ny), b = [B_1; ..; "
                        "B_m] ((m ny) x nu), stacked blocks.")
      .def(py::init([](const Array<double>& a, const Array<double>& b) {
             return MimoModel{to_matrix(a, "a"), to_matrix(b, "b")};
           }),
           py::arg("a"), py::arg("b"))
      .def_readonly("a", &MimoModel::a)
      .def_readonly("b", &MimoModel::b)
      .def_property_readonly("outputs", &MimoModel::outputs)
      .def_property_readonly("inputs", &MimoModel::inputs)
      .def("input_delay", &MimoModel::input_delay, py::arg("i"))
      .def("check", &MimoModel::check);
  m.def(
      "check_design_mimo",
      [](const MimoModel& model, const ipilc::Tuning<double>& t) {
        return ipilc::Gains<double, D, D, D, D, false, D, D>::check(model, {t.Q, t.S, t.gamma});
      },
      py::arg("model"), py::arg("tuning"), "Gains::check for ny outputs and nu inputs.");
  m.def(
      "gains_mimo",
      [](const MimoModel& model, const ipilc::Tuning<double>& t, Index limit) {
        ipilc::Gains<double, D, D, D, D, false, D, D> g;
        raise_if(g.compute(model, {t.Q, t.S, t.gamma}, limit));
        py::dict out;
        out["markov"] = MatrixX<double>(g.g);
        out["k"] = MatrixX<double>(g.k);
        out["cy"] = MatrixX<double>(g.cy);
        out["cv"] = MatrixX<double>(g.cv);
        out["full_rank"] = g.full_rank;
        return out;
      },
      py::arg("model"), py::arg("tuning"), py::arg("limit") = ipilc::max_N,
      "Gains::compute with ny outputs and nu inputs: markov (N ny x nu), k, cy, cv (column (h-1) nu + i), full_rank.");
  m.def(
      "run_mimo",
      [](const MimoModel& model, const ipilc::Tuning<double>& tuning, const TaskData<double>& task,
         const ipilc::Settings<double>& settings, const py::object& initial_reference, Index iterations, Index keep,
         const MimoModel& plant, const py::object& disturbance, const py::object& noise, const py::object& u0,
         const py::object& y0, const py::object& lambda0s, const ConstraintsData<double>* constraints,
         const ipilc::RlsSettings<double>* adapt, bool stop, bool float32) {
        return float32 ? run_mimo<float>(model, tuning, task, settings, initial_reference, iterations, keep, plant,
                                         disturbance, noise, u0, y0, lambda0s, constraints, adapt, stop)
                       : run_mimo<double>(model, tuning, task, settings, initial_reference, iterations, keep, plant,
                                          disturbance, noise, u0, y0, lambda0s, constraints, adapt, stop);
      },
      py::arg("model"), py::arg("tuning"), py::arg("task"), py::arg("settings"), py::kw_only(),
      py::arg("initial_reference"), py::arg("iterations"), py::arg("keep"), py::arg("plant"),
      py::arg("disturbance") = py::none(), py::arg("noise") = py::none(), py::arg("u0") = py::none(),
      py::arg("y0") = py::none(), py::arg("lambda0s") = py::none(), py::arg("constraints") = py::none(),
      py::arg("adapt") = py::none(), py::arg("stop") = false, py::arg("float32") = false,
      "Run `iterations` batches of multivariable IPILC against a CARIMA plant; arrays flat and time-major in, "
      "(K, T+1, ny) and (K, T, nu) out.");
  m.def("wood_berry", &wood_berry, py::arg("gains") = py::none(), py::arg("delays") = py::none(),
        "The Wood-Berry column (detail/wood_berry.hpp): the controller's model (a, b: one time constant per row), "
        "the exact column (plant_a, plant_b: one denominator per row), stacked; its task and tuning. gains (2 x 2 "
        "factors) and delays (2 x 2 samples added) change the plant: a robustness study's.");
  m.def(
      "initial_reference_mimo",
      [](const std::string& mode, const TaskData<double>& task, const py::object& start) {
        const ipilc::Task<double> t = task.task();
        raise_if(t.check());
        const auto y0 = in_precision<double>(start, {t.ny}, "start");
        ipilc::Vector<double> r((t.T + 1) * t.ny);
        const ipilc::InitialReference kind = mode == "linear" ? ipilc::InitialReference::linear
                                             : mode == "zero" ? ipilc::InitialReference::zero
                                                              : ipilc::InitialReference::smooth;
        if (mode != "linear" && mode != "zero" && mode != "smooth")
          throw py::value_error("initial_reference must be 'smooth', 'linear' or 'zero'");
        ipilc::initial_reference(kind, t, r, y0 ? y0->data() : nullptr);
        return r;
      },
      py::arg("mode"), py::arg("task"), py::arg("start") = py::none(),
      "ipilc::initial_reference for ny outputs: r(0..T) time-major, (T+1) ny values.");
}

}  // namespace ipilc_py
