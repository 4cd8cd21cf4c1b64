// _core.Online: the per-sample controller for a real plant (double, dynamic sizes).
#pragma once

#include <memory>

#include "common.hpp"

namespace ipilc_py {

// Owns the batch memory that its controller views; not copyable, so the view stays valid.
class Online {
 public:
  Online(const Array<double>& a, const Array<double>& b, const Array<double>& Q, const Array<double>& S,
         const Array<long long>& times_in, const Array<double>& r0, double lambda0)
      : times_(to_times(times_in)), r_(to_vector(r0, "initial_reference")) {
    const Index T = batch_length(r_.size());
    y_.setZero(T + 1);
    u_.setZero(T);
    ipilc::Batch<double> batch(y_.data(), u_.data(), r_.data(), T, times_.data(), Index(times_.size()));
    raise_if(batch.check(), "task");
    raise_if(ipilc::Controller<double>::check_lambda0(lambda0), "lambda0");
    ctl_ = std::make_unique<ipilc::Controller<double>>(to_gains(a, b, Q, S), batch, lambda0);
  }
  Online(const Online&) = delete;
  Online& operator=(const Online&) = delete;

  void begin_batch() { ctl_->begin_batch(); }
  double step(double y) { return ctl_->step(y); }
  double end_batch(double y) { return ctl_->end_batch(y); }
  Index faults() const { return ctl_->faults(); }
  Index time() const { return ctl_->time(); }
  Index T() const { return ctl_->batch().T; }
  // Copies: Python never holds a pointer into this object's memory.
  ipilc::Vector<double> y() const { return y_; }
  ipilc::Vector<double> u() const { return u_; }
  ipilc::Vector<double> r() const { return r_; }

 private:
  std::vector<int> times_;
  ipilc::Vector<double> y_, u_, r_;
  std::unique_ptr<ipilc::Controller<double>> ctl_;
};

inline void expose_online(py::module_& m) {
  py::class_<Online>(m, "Online")
      .def(py::init<const Array<double>&, const Array<double>&, const Array<double>&, const Array<double>&,
                    const Array<long long>&, const Array<double>&, double>(),
           py::arg("a"), py::arg("b"), py::arg("Q"), py::arg("S"), py::arg("times"), py::arg("initial_reference"),
           py::arg("lambda0"))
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
