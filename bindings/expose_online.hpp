// _core.Online: the per-sample controller for a real plant (double, dynamic sizes).
#pragma once

#include <memory>
#include <optional>

#include "common.hpp"

namespace ipilc_py {

// Owns the batch memory (with its undo storage, for abort_batch) and the task that its controller
// views; not copyable, so the views stay valid. u0, y0: iteration 0 as recorded (None: from rest).
class Online {
 public:
  Online(const ipilc::Carima<double>& model, const ipilc::Tuning<double>& tuning, const TaskData<double>& task,
         const ipilc::Settings<double>& settings, const Array<double>& r0, const py::object& u0_in,
         const py::object& y0_in, const ConstraintsData<double>* constraints, const ipilc::RlsSettings<double>* rls)
      : task_(task),
        r_(to_vector(r0, "initial_reference")),
        bounds_(constraints ? *constraints : ConstraintsData<double>{}),
        limits_(bounds_.constraints()) {
    check_length(task_.T);
    const Index T = task_.T;
    if (r_.size() != T + 1) throw py::value_error("initial_reference must have T+1 values");
    const InitialBatch<double> first(u0_in, y0_in, T);
    y_ = first.y0 ? to_vector(*first.y0, "y0") : ipilc::Vector<double>::Zero(T + 1);
    u_ = first.u0 ? to_vector(*first.u0, "u0") : ipilc::Vector<double>::Zero(T);
    undo_.setZero(3 * T + 2);
    ipilc::Settings<double> s = settings;
    s.start = first.start();
    ipilc::Status status;
    {
      py::gil_scoped_release release;  // the gains of a long horizon take a while
      status = ctl_.setup(model, tuning, task_.task(),
                          ipilc::Batch<double>(y_.data(), u_.data(), r_.data(), T, undo_.data()), s, &limits_, rls);
    }
    raise_if(status);
  }
  Online(const Online&) = delete;
  Online& operator=(const Online&) = delete;

  // Each call first asks the core whether it comes in order (RuntimeError if not).
  void begin_batch() {
    raise_out_of_order("begin_batch()", ctl_.expect(ipilc::Call::begin));
    ctl_.begin_batch();
  }
  double step(double y) {
    raise_out_of_order("step()", ctl_.expect(ipilc::Call::step));
    return ctl_.step(y);
  }
  double end_batch(double y) {
    raise_out_of_order("end_batch()", ctl_.expect(ipilc::Call::end));
    return ctl_.end_batch(y);
  }
  void applied(double u) {
    raise_out_of_order("applied()", ctl_.expect(ipilc::Call::applied));
    raise_if(ctl_.applied(u));
  }
  void between(const std::string& what) const { raise_out_of_order(what.c_str(), ctl_.expect(ipilc::Call::between)); }
  bool open() const { return ctl_.open(); }
  Index relaxed() const { return ctl_.relaxed(); }
  void abort_batch() { raise_if(ctl_.abort_batch()); }
  Index faults() const { return ctl_.faults(); }
  ipilc::Status verdict() const { return ctl_.batch_status(); }  // of the last ended batch
  double level() const { return ctl_.level(); }
  Index time() const { return ctl_.time(); }
  Index T() const { return task_.T; }
  ipilc::Vector<double> model() const {  // a1..an, b1..bm of the model in use
    ipilc::Vector<double> th(ctl_.model().a.size() + ctl_.model().b.size());
    th << ctl_.model().a, ctl_.model().b;
    return th;
  }
  Index unexcited() const { return ctl_.unexcited(); }
  Index rejected() const { return ctl_.rejected(); }
  Index faulty() const { return ctl_.faulty(); }
  // Copies: Python never holds a pointer into this object's memory.
  ipilc::Vector<double> y() const { return y_; }
  ipilc::Vector<double> u() const { return u_; }
  ipilc::Vector<double> r() const { return r_; }

 private:
  TaskData<double> task_;
  ipilc::Vector<double> y_, u_, r_, undo_;
  ConstraintsData<double> bounds_;
  ipilc::Constraints<double> limits_;  // views bounds_
  ipilc::Adaptive<double, ipilc::Dynamic, ipilc::Dynamic, ipilc::Dynamic, ipilc::Dynamic, ipilc::QpLimiter> ctl_;
};

inline void expose_online(py::module_& m) {
  py::class_<Online>(m, "Online")
      .def(py::init<const ipilc::Carima<double>&, const ipilc::Tuning<double>&, const TaskData<double>&,
                    const ipilc::Settings<double>&, const Array<double>&, const py::object&, const py::object&,
                    const ConstraintsData<double>*, const ipilc::RlsSettings<double>*>(),
           py::arg("model"), py::arg("tuning"), py::arg("task"), py::arg("settings"), py::kw_only(),
           py::arg("initial_reference"), py::arg("u0") = py::none(), py::arg("y0") = py::none(),
           py::arg("constraints") = py::none(), py::arg("adapt") = py::none())
      .def("begin_batch", &Online::begin_batch)
      .def("step", &Online::step, py::arg("y"))
      .def("end_batch", &Online::end_batch, py::arg("y"))
      .def("abort_batch", &Online::abort_batch)
      .def("applied", &Online::applied, py::arg("u"))
      .def("between", &Online::between, py::arg("what"))
      .def_property_readonly("open", &Online::open)
      .def_property_readonly("relaxed", &Online::relaxed)
      .def_property_readonly("faults", &Online::faults)
      .def_property_readonly("verdict", &Online::verdict)
      .def_property_readonly("level", &Online::level)
      .def_property_readonly("time", &Online::time)
      .def_property_readonly("T", &Online::T)
      .def_property_readonly("model", &Online::model)
      .def_property_readonly("unexcited", &Online::unexcited)
      .def_property_readonly("rejected", &Online::rejected)
      .def_property_readonly("faulty", &Online::faulty)
      .def_property_readonly("y", &Online::y)
      .def_property_readonly("u", &Online::u)
      .def_property_readonly("reference", &Online::r);
}

}  // namespace ipilc_py
