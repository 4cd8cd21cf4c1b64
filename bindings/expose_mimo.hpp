// _core's multivariable layer (docs/mimo.md): CarimaMimo, run_mimo, OnlineMimo, gains_mimo and the
// Wood-Berry case. The controller is ipilc::Controller with ny, nu Dynamic; a SISO model goes through _core.run.
#pragma once

#include "common.hpp"
#include "ipilc/detail/wood_berry.hpp"

namespace ipilc_py {

constexpr int D = ipilc::Dynamic;
using MimoModel = ipilc::Carima<double, D, D, D, D>;
template <class Scalar, template <class, int, int, int, int, int, int> class Limiter = ipilc::NoLimiter>
using MimoController = ipilc::Controller<Scalar, D, D, D, D, Limiter, D, D>;
// With an estimator between batches (ipilc::Adaptive; without RlsSettings the Controller to the bit).
template <class Scalar, template <class, int, int, int, int, int, int> class Limiter = ipilc::NoLimiter>
using MimoAdaptive = ipilc::Adaptive<Scalar, D, D, D, D, Limiter, D, D>;

// An array of the given shape, or ValueError naming it and the shape it needs (never broadcast).
template <class Scalar>
Array<Scalar> shaped(const py::object& x, std::initializer_list<Index> shape, const char* name) {
  std::optional<Array<Scalar>> a = in_precision<Scalar>(x, shape, name);
  if (!a) throw py::value_error(std::string(name) + " is required");
  return *a;
}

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
  if (iterations < 1) throw py::value_error("iterations must be >= 1");
  if (keep < 0 || keep > iterations) throw py::value_error("keep must lie in 0..iterations");
  const Index s = task.task().s;
  const Array<Scalar> r0 = shaped<Scalar>(initial_reference, {(T + 1) * p}, "initial_reference");
  const auto w = in_precision<Scalar>(disturbance, {iterations, (T + 1) * p}, "disturbance");
  if (w) raise_if(ipilc::check_range(ipilc::Status::disturbance, w->data(), w->size(), s));
  const auto nz = in_precision<Scalar>(noise, {iterations, (T + 1) * p}, "noise");
  if (nz) raise_if(ipilc::check_range(ipilc::Status::noise, nz->data(), nz->size(), s));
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

  Array<Scalar> errors(iterations), y({keep, T + 1, p}), u({keep, T, q}), r({keep, T + 1, p});
  std::optional<Array<Scalar>> y_plant;
  if (nz) y_plant.emplace(std::vector<py::ssize_t>{keep, T + 1, p});
  py::array_t<Index> faults(iterations), relaxed(iterations);
  Index diverged_at = 0;
  std::vector<ipilc::Status> verdicts(static_cast<size_t>(iterations), ipilc::Status::ok);
  ipilc::Vector<Scalar> ys, us;
  if (keep == 0) {
    ys.resize((T + 1) * p);
    us.resize(T * q);
  }
  Scalar* yb = keep ? y.mutable_data() + (keep - 1) * (T + 1) * p : ys.data();
  Scalar* ub = keep ? u.mutable_data() + (keep - 1) * T * q : us.data();
  if (u0) {
    std::copy(y0->data(), y0->data() + (T + 1) * p, yb);
    std::copy(u0->data(), u0->data() + T * q, ub);
  }
  ipilc::Vector<Scalar> rs = Eigen::Map<const ipilc::Vector<Scalar>>(r0.data(), (T + 1) * p);
  const ipilc::Batch<Scalar> batch(yb, ub, rs.data(), T, ipilc::Channels{p, q});
  const ipilc::Record<Scalar> rec{errors.mutable_data(),
                                  faults.mutable_data(),
                                  y.mutable_data(),
                                  u.mutable_data(),
                                  r.mutable_data(),
                                  keep,
                                  y_plant ? y_plant->mutable_data() : nullptr,
                                  &diverged_at,
                                  nullptr,
                                  relaxed.mutable_data(),
                                  verdicts.data()};
  ipilc::RunOptions<Scalar> options;
  options.disturbance = w ? w->data() : nullptr;
  options.noise = nz ? nz->data() : nullptr;
  options.stop = stop;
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
  const Index ran = stop && diverged_at != 0 ? diverged_at : iterations;
  const auto batches = [&](const py::array& x) -> py::object { return x[py::slice(0, ran, 1)]; };
  const auto rows = [&](const py::array& x) -> py::object { return keep == iterations ? batches(x) : py::object(x); };
  py::dict out;
  out["errors"] = batches(errors);
  out["faults"] = batches(faults);
  out["relaxed"] = batches(relaxed);
  out["diverged_at"] = diverged_at;
  py::array_t<int> verdict(ran);
  for (Index k = 0; k < ran; ++k) verdict.mutable_at(k) = static_cast<int>(verdicts[static_cast<size_t>(k)]);
  out["verdicts"] = verdict;
  out["level"] = level;
  out["y"] = rows(y);
  out["u"] = rows(u);
  out["reference"] = rows(r);
  if (y_plant) out["y_plant"] = rows(*y_plant);
  if (keep == 0) {
    out["memory_y"] = std::move(ys);
    out["memory_u"] = std::move(us);
  }
  out["next_reference"] = std::move(rs);
  if (rls) {
    out["models_a"] = batches(models_a);
    out["models_b"] = batches(models_b);
    out["unexcited"] = unexcited;
    out["rejected"] = rejected;
    out["faulty"] = faulty;
  }
  return out;
}

// _core.OnlineMimo: _core.Online for ny outputs and nu inputs (input bounds, adaptation; Python's
// Online keeps its state from y, u and the reference): step(y) reads ny values and returns nu.
// Owns the batch memory, its undo storage and the task that its controller views; not copyable,
// so the views stay valid. u0, y0: iteration 0 as recorded (None: from rest), flat, time-major.
class OnlineMimo {
 public:
  OnlineMimo(const MimoModel& model, const ipilc::Tuning<double>& tuning, const TaskData<double>& task,
             const ipilc::Settings<double>& settings, const py::object& r0, const py::object& u0_in,
             const py::object& y0_in, const py::object& lambda0s_in, const ConstraintsData<double>* constraints,
             const ipilc::RlsSettings<double>* adapt)
      : task_(task), bounds_(constraints ? *constraints : ConstraintsData<double>{}), limits_(bounds_.constraints()) {
    check_length(task_.T);
    raise_if(model.check());
    const Index T = task_.T, p = model.outputs(), q = model.inputs();
    r_ = to_vector(shaped<double>(r0, {(T + 1) * p}, "initial_reference"), "initial_reference");
    const auto u0 = in_precision<double>(u0_in, {T * q}, "initial_batch u0");
    const auto y0 = in_precision<double>(y0_in, {(T + 1) * p}, "initial_batch y0");
    if (bool(u0) != bool(y0)) throw py::value_error("initial_batch needs both u0 and y0");
    y_ = y0 ? to_vector(*y0, "y0") : ipilc::Vector<double>::Zero((T + 1) * p);
    u_ = u0 ? to_vector(*u0, "u0") : ipilc::Vector<double>::Zero(T * q);
    const auto lambdas = in_precision<double>(lambda0s_in, {p}, "lambda0");
    ipilc::Settings<double> s = settings;
    s.start = u0 ? ipilc::Start::memory : ipilc::Start::rest;
    s.lambda0s = lambdas ? lambdas->data() : nullptr;  // read at setup
    ipilc::Batch<double> batch(y_.data(), u_.data(), r_.data(), T, ipilc::Channels{p, q});
    undo_.setZero(batch.undo_size());
    batch.undo = undo_.data();
    ipilc::Status status;
    {
      py::gil_scoped_release release;  // the gains of a long horizon take a while
      status = ctl_.setup(model, {tuning.Q, tuning.S, tuning.gamma}, task_.task(), batch, s,
                          limits_.any() ? &limits_ : nullptr, adapt);
    }
    raise_if(status);
  }
  OnlineMimo(const OnlineMimo&) = delete;
  OnlineMimo& operator=(const OnlineMimo&) = delete;

  // Each call first asks the core whether it comes in order (RuntimeError if not).
  void begin_batch() {
    raise_out_of_order("begin_batch()", ctl_.expect(ipilc::Call::begin));
    ctl_.begin_batch();
  }
  ipilc::Vector<double> step(const Array<double>& y) {
    sized(y, ctl_.outputs(), "y");
    raise_out_of_order("step()", ctl_.expect(ipilc::Call::step));
    ipilc::Vector<double> u(ctl_.inputs());
    ctl_.step(y.data(), u.data());
    return u;
  }
  double end_batch(const Array<double>& y) {
    sized(y, ctl_.outputs(), "y");
    raise_out_of_order("end_batch()", ctl_.expect(ipilc::Call::end));
    return ctl_.end_batch(y.data());
  }
  void applied(const Array<double>& u) {
    sized(u, ctl_.inputs(), "u");
    raise_out_of_order("applied()", ctl_.expect(ipilc::Call::applied));
    raise_if(ctl_.applied(u.data()));
  }
  void between(const std::string& what) const { raise_out_of_order(what.c_str(), ctl_.expect(ipilc::Call::between)); }
  bool open() const { return ctl_.open(); }
  void abort_batch() { raise_if(ctl_.abort_batch()); }
  Index faults() const { return ctl_.faults(); }
  Index relaxed() const { return ctl_.relaxed(); }
  // With adapt: the model in use (stacked a, b as CarimaMimo's) and the estimator's counts.
  py::tuple model() const { return py::make_tuple(MatrixX<double>(ctl_.model().a), MatrixX<double>(ctl_.model().b)); }
  Index unexcited() const { return ctl_.unexcited(); }
  Index rejected() const { return ctl_.rejected(); }
  Index faulty() const { return ctl_.faulty(); }
  ipilc::Status verdict() const { return ctl_.batch_status(); }  // of the last ended batch
  double level() const { return ctl_.level(); }
  Index time() const { return ctl_.time(); }
  Index T() const { return task_.T; }
  // Copies, flat and time-major: Python never holds a pointer into this object's memory.
  ipilc::Vector<double> y() const { return y_; }
  ipilc::Vector<double> u() const { return u_; }
  ipilc::Vector<double> r() const { return r_; }

 private:
  static void sized(const Array<double>& x, Index size, const char* name) {
    if (x.ndim() != 1 || x.shape(0) != size)
      throw py::value_error(std::string(name) + " must have " + std::to_string(size) + " values, one per " +
                            (name[0] == 'y' ? "output" : "input"));
  }
  TaskData<double> task_;
  ConstraintsData<double> bounds_;  // the bounds' storage, viewed by limits_ and the controller
  ipilc::Constraints<double> limits_;
  ipilc::Vector<double> y_, u_, r_, undo_;
  // Without bounds the unconstrained step, without adapt the Controller, both to the bit.
  MimoAdaptive<double, ipilc::QpLimiter> ctl_;
};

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
  py::class_<OnlineMimo>(m, "OnlineMimo")
      .def(py::init<const MimoModel&, const ipilc::Tuning<double>&, const TaskData<double>&,
                    const ipilc::Settings<double>&, const py::object&, const py::object&, const py::object&,
                    const py::object&, const ConstraintsData<double>*, const ipilc::RlsSettings<double>*>(),
           py::arg("model"), py::arg("tuning"), py::arg("task"), py::arg("settings"), py::kw_only(),
           py::arg("initial_reference"), py::arg("u0") = py::none(), py::arg("y0") = py::none(),
           py::arg("lambda0s") = py::none(), py::arg("constraints") = py::none(), py::arg("adapt") = py::none())
      .def("begin_batch", &OnlineMimo::begin_batch)
      .def("step", &OnlineMimo::step, py::arg("y"))
      .def("end_batch", &OnlineMimo::end_batch, py::arg("y"))
      .def("abort_batch", &OnlineMimo::abort_batch)
      .def("applied", &OnlineMimo::applied, py::arg("u"))
      .def("between", &OnlineMimo::between, py::arg("what"))
      .def_property_readonly("open", &OnlineMimo::open)
      .def_property_readonly("faults", &OnlineMimo::faults)
      .def_property_readonly("relaxed", &OnlineMimo::relaxed)
      .def_property_readonly("model", &OnlineMimo::model)
      .def_property_readonly("unexcited", &OnlineMimo::unexcited)
      .def_property_readonly("rejected", &OnlineMimo::rejected)
      .def_property_readonly("faulty", &OnlineMimo::faulty)
      .def_property_readonly("verdict", &OnlineMimo::verdict)
      .def_property_readonly("level", &OnlineMimo::level)
      .def_property_readonly("time", &OnlineMimo::time)
      .def_property_readonly("T", &OnlineMimo::T)
      .def_property_readonly("y", &OnlineMimo::y)
      .def_property_readonly("u", &OnlineMimo::u)
      .def_property_readonly("reference", &OnlineMimo::r);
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
