// _core.Online: the per-sample controller for a real plant (double, dynamic sizes).
#pragma once

#include <memory>

#include "common.hpp"

namespace ipilc_py {

// Owns the batch memory and the task that its controller views; not copyable, so the views stay
// valid.
class Online {
 public:
  Online(const Array<double>& a, const Array<double>& b, const Array<double>& Q, const Array<double>& S,
         const Array<long long>& times, const Array<double>& values, const Array<double>& r0,
         const std::string& reference, double lambda0)
      : task_(times, values, r0.ndim() == 1 ? r0.shape(0) - 1 : 0), r_(to_vector(r0, "initial_reference")) {
    check_length(task_.T);
    y_.setZero(task_.T + 1);
    u_.setZero(task_.T);
    const ipilc::Carima<double> model = to_model(a, b);
    const ipilc::Tuning<double> tuning = to_tuning(Q, S);
    const ipilc::ReferenceMode mode = to_mode(reference);
    ipilc::Status status;
    {
      py::gil_scoped_release release;  // the gains of a long horizon take a while
      status = ctl_.setup(model, tuning, task_.task(), ipilc::Batch<double>(y_.data(), u_.data(), r_.data(), task_.T),
                          mode, lambda0);
    }
    raise_if(status);
  }
  Online(const Online&) = delete;
  Online& operator=(const Online&) = delete;

  void begin_batch() { ctl_.begin_batch(); }
  double step(double y) { return ctl_.step(y); }
  double end_batch(double y) { return ctl_.end_batch(y); }
  Index faults() const { return ctl_.faults(); }
  Index time() const { return ctl_.time(); }
  Index T() const { return task_.T; }
  // Copies: Python never holds a pointer into this object's memory.
  ipilc::Vector<double> y() const { return y_; }
  ipilc::Vector<double> u() const { return u_; }
  ipilc::Vector<double> r() const { return r_; }

 private:
  TaskData<double> task_;
  ipilc::Vector<double> y_, u_, r_;
  ipilc::Controller<double> ctl_;
};

inline void expose_online(py::module_& m) {
  py::class_<Online>(m, "Online")
      .def(py::init<const Array<double>&, const Array<double>&, const Array<double>&, const Array<double>&,
                    const Array<long long>&, const Array<double>&, const Array<double>&, const std::string&,
                    double>(),
           py::arg("a"), py::arg("b"), py::arg("Q"), py::arg("S"), py::arg("times"), py::arg("values"),
           py::arg("initial_reference"), py::arg("reference"), py::arg("lambda0"))
      .def("begin_batch", &Online::begin_batch)
      .def("step", &Online::step, py::arg("y"))
      .def("end_batch", &Online::end_batch, py::arg("y"))
      .def_property_readonly("faults", &Online::faults)
      .def_property_readonly("time", &Online::time)
      .def_property_readonly("T", &Online::T)
      .def_property_readonly("y", &Online::y)
      .def_property_readonly("u", &Online::u)
      .def_property_readonly("reference", &Online::r);
}

}  // namespace ipilc_py
