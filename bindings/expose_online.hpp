// _core.Online and _core.OnlineMimo: the per-sample controller for a real plant (double, dynamic
// sizes), one class template over the controller: Online is its 1 x 1 case, whose step reads and
// returns one value; OnlineMimo reads ny values and returns nu, flat and time-major (docs/mimo.md).
#pragma once

#include <string>

#include "common.hpp"

namespace ipilc_py {

// Owns the batch memory (with its undo storage, for abort_batch) and the task that its controller
// views; not copyable, so the views stay valid. u0, y0: iteration 0 as recorded (None: from rest),
// flat and time-major; lambda0s: one lambda_0 per output (None: settings.lambda0 for all). Without
// bounds the unconstrained step, without adapt the Controller, both to the bit (ipilc::Adaptive).
template <class Model, class Ctl>
class OnlineOf {
 public:
  static constexpr bool siso = Ctl::siso;
  using Y = std::conditional_t<siso, double, const Array<double>&>;   // a measurement: one value, or ny
  using U = std::conditional_t<siso, double, ipilc::Vector<double>>;  // the input: one value, or nu
  using UIn = std::conditional_t<siso, double, const Array<double>&>;

  OnlineOf(const Model& model, const ipilc::Tuning<double>& tuning, const TaskData<double>& task,
           const ipilc::Settings<double>& settings, const py::object& r0, const py::object& u0_in,
           const py::object& y0_in, const py::object& lambda0s_in, const ConstraintsData<double>* constraints,
           const ipilc::RlsSettings<double>* adapt)
      : task_(task), bounds_(constraints ? *constraints : ConstraintsData<double>{}), limits_(bounds_.constraints()) {
    check_length(task_.T);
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
      status = ctl_.setup(model, {tuning.Q, tuning.S, tuning.gamma}, task_.task(), batch, s, &limits_, adapt);
    }
    raise_if(status);
  }
  OnlineOf(const OnlineOf&) = delete;
  OnlineOf& operator=(const OnlineOf&) = delete;

  // Each call first asks the core whether it comes in order (RuntimeError if not).
  void begin_batch() {
    raise_out_of_order("begin_batch()", ctl_.expect(ipilc::Call::begin));
    ctl_.begin_batch();
  }
  U step(Y y) {
    if constexpr (siso) {
      raise_out_of_order("step()", ctl_.expect(ipilc::Call::step));
      return ctl_.step(y);
    } else {
      sized(y, ctl_.outputs(), "y");
      raise_out_of_order("step()", ctl_.expect(ipilc::Call::step));
      ipilc::Vector<double> u(ctl_.inputs());
      ctl_.step(y.data(), u.data());
      return u;
    }
  }
  double end_batch(Y y) {
    if constexpr (siso) {
      raise_out_of_order("end_batch()", ctl_.expect(ipilc::Call::end));
      return ctl_.end_batch(y);
    } else {
      sized(y, ctl_.outputs(), "y");
      raise_out_of_order("end_batch()", ctl_.expect(ipilc::Call::end));
      return ctl_.end_batch(y.data());
    }
  }
  void applied(UIn u) {
    if constexpr (siso) {
      raise_out_of_order("applied()", ctl_.expect(ipilc::Call::applied));
      raise_if(ctl_.applied(u));
    } else {
      sized(u, ctl_.inputs(), "u");
      raise_out_of_order("applied()", ctl_.expect(ipilc::Call::applied));
      raise_if(ctl_.applied(u.data()));
    }
  }
  void between(const std::string& what) const { raise_out_of_order(what.c_str(), ctl_.expect(ipilc::Call::between)); }
  bool open() const { return ctl_.open(); }
  void abort_batch() { raise_if(ctl_.abort_batch()); }
  Index faults() const { return ctl_.faults(); }
  Index relaxed() const { return ctl_.relaxed(); }
  Index predicted() const { return ctl_.predicted(); }
  Index measured() const { return ctl_.measured(); }
  // The model in use (with adapt, the estimate): a1..an, b1..bm (SISO), or the stacked a, b of
  // CarimaMimo.
  py::object model() const {
    if constexpr (siso) {
      ipilc::Vector<double> th(ctl_.model().a.size() + ctl_.model().b.size());
      th << ctl_.model().a, ctl_.model().b;
      return py::cast(th);
    } else {
      return py::make_tuple(MatrixX<double>(ctl_.model().a), MatrixX<double>(ctl_.model().b));
    }
  }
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
  Ctl ctl_;
};

using Online = OnlineOf<ipilc::Carima<double>, ipilc::Adaptive<double, D, D, D, D, ipilc::QpLimiter>>;
using OnlineMimo = OnlineOf<MimoModel, MimoAdaptive<double, ipilc::QpLimiter>>;

template <class O, class Model>
void bind_online_class(py::module_& m, const char* name, const char* doc) {
  py::class_<O>(m, name, doc)
      .def(py::init<const Model&, const ipilc::Tuning<double>&, const TaskData<double>&, const ipilc::Settings<double>&,
                    const py::object&, const py::object&, const py::object&, const py::object&,
                    const ConstraintsData<double>*, const ipilc::RlsSettings<double>*>(),
           py::arg("model"), py::arg("tuning"), py::arg("task"), py::arg("settings"), py::kw_only(),
           py::arg("initial_reference"), py::arg("u0") = py::none(), py::arg("y0") = py::none(),
           py::arg("lambda0s") = py::none(), py::arg("constraints") = py::none(), py::arg("adapt") = py::none())
      .def("begin_batch", &O::begin_batch)
      .def("step", &O::step, py::arg("y"))
      .def("end_batch", &O::end_batch, py::arg("y"))
      .def("abort_batch", &O::abort_batch)
      .def("applied", &O::applied, py::arg("u"))
      .def("between", &O::between, py::arg("what"))
      .def_property_readonly("open", &O::open)
      .def_property_readonly("faults", &O::faults)
      .def_property_readonly("relaxed", &O::relaxed)
      .def_property_readonly("predicted", &O::predicted)
      .def_property_readonly("measured", &O::measured)
      .def_property_readonly("model", &O::model)
      .def_property_readonly("unexcited", &O::unexcited)
      .def_property_readonly("rejected", &O::rejected)
      .def_property_readonly("faulty", &O::faulty)
      .def_property_readonly("verdict", &O::verdict)
      .def_property_readonly("level", &O::level)
      .def_property_readonly("time", &O::time)
      .def_property_readonly("T", &O::T)
      .def_property_readonly("y", &O::y)
      .def_property_readonly("u", &O::u)
      .def_property_readonly("reference", &O::r);
}

inline void expose_online(py::module_& m) {
  bind_online_class<Online, ipilc::Carima<double>>(m, "Online", "The per-sample controller of one input and output.");
  bind_online_class<OnlineMimo, MimoModel>(m, "OnlineMimo",
                                           "The per-sample controller of ny outputs and nu inputs (arrays flat and "
                                           "time-major).");
}

}  // namespace ipilc_py
