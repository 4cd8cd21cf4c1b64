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
  Online(const Array<double>& a, const Array<double>& b, const Array<double>& Q, const Array<double>& S,
         double gamma, const Array<long long>& times, const Array<double>& values, const Array<double>& r0,
         const std::string& reference, double lambda0, const py::object& u0_in, const py::object& y0_in,
         const py::object& adapt_in, double divergence, const py::tuple& bounds)
      : task_(times, values, r0.ndim() == 1 ? r0.shape(0) - 1 : 0), r_(to_vector(r0, "initial_reference")),
        bounds_(bounds), limits_(bounds_.constraints()) {
    check_length(task_.T);
    const Index T = task_.T;
    const InitialBatch<double> first(u0_in, y0_in, T);
    y_ = first.y0 ? to_vector(*first.y0, "y0") : ipilc::Vector<double>::Zero(T + 1);
    u_ = first.u0 ? to_vector(*first.u0, "u0") : ipilc::Vector<double>::Zero(T);
    undo_.setZero(3 * T + 2);
    const ipilc::Carima<double> model = to_model(a, b);
    const ipilc::Tuning<double> tuning = to_tuning(Q, S, gamma);
    const ipilc::ReferenceMode mode = to_mode(reference);
    const auto rls = to_rls<double>(adapt_in);
    ipilc::Status status;
    {
      py::gil_scoped_release release;  // the gains of a long horizon take a while
      status = ctl_.setup(model, tuning, task_.task(),
                          ipilc::Batch<double>(y_.data(), u_.data(), r_.data(), T, undo_.data()), mode, lambda0,
                          first.start(), rls ? &*rls : nullptr, &limits_);
      if (status == ipilc::Status::ok) status = ctl_.guard(divergence);
    }
    raise_if(status);
  }
  Online(const Online&) = delete;
  Online& operator=(const Online&) = delete;

  void begin_batch() { ctl_.begin_batch(); }
  double step(double y) { return ctl_.step(y); }
  double end_batch(double y) { return ctl_.end_batch(y); }
  void applied(double u) { raise_if(ctl_.applied(u)); }
  Index relaxed() const { return ctl_.relaxed(); }
  void abort_batch() { raise_if(ctl_.abort_batch()); }
  Index faults() const { return ctl_.faults(); }
  bool diverging() const { return ctl_.batch_status() == ipilc::Status::diverging; }  // the last ended batch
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
  ipilc::Adaptive<double, ipilc::Dynamic, ipilc::Dynamic, ipilc::Dynamic, ipilc::Dynamic, true> ctl_;
};

inline void expose_online(py::module_& m) {
  py::class_<Online>(m, "Online")
      .def(py::init<const Array<double>&, const Array<double>&, const Array<double>&, const Array<double>&, double,
                    const Array<long long>&, const Array<double>&, const Array<double>&, const std::string&, double,
                    const py::object&, const py::object&, const py::object&, double, const py::tuple&>(),
           py::arg("a"), py::arg("b"), py::arg("Q"), py::arg("S"), py::arg("gamma"), py::arg("times"),
           py::arg("values"), py::arg("initial_reference"), py::arg("reference"), py::arg("lambda0"), py::arg("u0"),
           py::arg("y0"), py::arg("adapt"), py::arg("divergence"), py::arg("bounds"))
      .def("begin_batch", &Online::begin_batch)
      .def("step", &Online::step, py::arg("y"))
      .def("end_batch", &Online::end_batch, py::arg("y"))
      .def("abort_batch", &Online::abort_batch)
      .def("applied", &Online::applied, py::arg("u"))
      .def_property_readonly("relaxed", &Online::relaxed)
      .def_property_readonly("faults", &Online::faults)
      .def_property_readonly("diverging", &Online::diverging)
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
