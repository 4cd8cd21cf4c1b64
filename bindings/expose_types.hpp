// _core's classes: the core's own value types (Carima, Tuning, Task, Constraints, Actuator,
// RlsSettings, Settings) in double, bound field by field, each with its core check(). Python builds
// them once per call and hands them to run, Online, gains and batch_map.
#pragma once

#include "common.hpp"

namespace ipilc_py {

inline void expose_types(py::module_& m) {
  py::enum_<ipilc::ReferenceMode>(m, "ReferenceMode", "The reference of eqs. (7)-(8): updating (UR) or fixed (FR).")
      .value("updating", ipilc::ReferenceMode::updating)
      .value("fixed", ipilc::ReferenceMode::fixed);
  py::enum_<ipilc::Start>(m, "Start", "Where the first batch starts: rest, or the batch memory as given.")
      .value("rest", ipilc::Start::rest)
      .value("memory", ipilc::Start::memory);

  using Settings = ipilc::Settings<double>;
  py::class_<Settings>(m, "Settings",
                       "ipilc::Settings: reference, lambda0, start, divergence, the supervisor's window, tolerance "
                       "and growth (Defaults).")
      .def(py::init([](ipilc::ReferenceMode reference, double lambda0, ipilc::Start start, double divergence,
                       Index window, double tolerance, double growth) {
             return Settings{reference, lambda0, start, divergence, window, tolerance, growth};
           }),
           py::kw_only(), py::arg("reference") = ipilc::ReferenceMode::updating,
           py::arg("lambda0") = ipilc::Defaults::lambda0, py::arg("start") = ipilc::Start::rest,
           py::arg("divergence") = ipilc::Defaults::divergence, py::arg("window") = ipilc::Defaults::window,
           py::arg("tolerance") = ipilc::Defaults::tolerance, py::arg("growth") = ipilc::Defaults::growth)
      .def_readwrite("reference", &Settings::reference)
      .def_readwrite("lambda0", &Settings::lambda0)
      .def_readwrite("start", &Settings::start)
      .def_readwrite("divergence", &Settings::divergence)
      .def_readwrite("window", &Settings::window)
      .def_readwrite("tolerance", &Settings::tolerance)
      .def_readwrite("growth", &Settings::growth)
      .def(
          "check", [](const Settings& s, Index ny) { return s.check(ny); }, py::arg("ny") = 1);

  using Model = ipilc::Carima<double>;
  py::class_<Model>(m, "Carima", "ipilc::Carima: a = [a1..an], b = [b1..bm] (the leading 1 of A implied).")
      .def(py::init([](const Array<double>& a, const Array<double>& b) {
             return Model{to_vector(a, "a"), to_vector(b, "b")};
           }),
           py::arg("a"), py::arg("b"))
      .def_readonly("a", &Model::a)
      .def_readonly("b", &Model::b)
      .def("check", &Model::check);

  using Tuning = ipilc::Tuning<double>;
  py::class_<Tuning>(m, "Tuning", "ipilc::Tuning: Q (N x N), S (M x M), the learning gain gamma.")
      .def(py::init([](const Array<double>& Q, const Array<double>& S, double gamma) {
             return Tuning{to_matrix(Q, "Q"), to_matrix(S, "S"), gamma};
           }),
           py::arg("Q"), py::arg("S"), py::arg("gamma") = ipilc::Defaults::gamma)
      .def_readonly("Q", &Tuning::Q)
      .def_readonly("S", &Tuning::S)
      .def_readonly("gamma", &Tuning::gamma);
  m.def(
      "check_design",
      [](const Model& model, const Tuning& tuning) { return ipilc::Gains<double>::check(model, tuning); },
      py::arg("model"), py::arg("tuning"), "Gains::check: the rules on a model and a tuning, without the gains.");

  using Task = TaskData<double>;
  py::class_<Task>(m, "Task", "ipilc::Task with its storage: critical times, targets, the batch length T.")
      .def(py::init<const Array<long long>&, const Array<double>&, Index, const py::object&, Index>(), py::arg("times"),
           py::arg("values"), py::arg("T"), py::kw_only(), py::arg("outputs") = py::none(), py::arg("ny") = 1)
      .def_readonly("T", &Task::T)
      .def_readonly("ny", &Task::ny)
      .def("check", [](const Task& t) { return t.task().check(); });

  using Constraints = ConstraintsData<double>;
  py::class_<Constraints>(m, "Constraints",
                          "ipilc::Constraints with its storage: u_min, u_max, du_max, v_max, each None, 1, nu or T nu "
                          "values; y_min, y_max, each None, 1, ny or T ny values (time-major).")
      .def(py::init<const py::object&, const py::object&, const py::object&, const py::object&, const py::object&,
                    const py::object&>(),
           py::kw_only(), py::arg("u_min") = py::none(), py::arg("u_max") = py::none(), py::arg("du_max") = py::none(),
           py::arg("v_max") = py::none(), py::arg("y_min") = py::none(), py::arg("y_max") = py::none())
      .def(
          "check", [](const Constraints& c, Index T, Index nu, Index ny) { return c.constraints().check(T, nu, ny); },
          py::arg("T"), py::arg("nu") = 1, py::arg("ny") = 1);

  using Actuator = ipilc::Actuator<double>;
  py::class_<Actuator>(m, "Actuator", "ipilc::Actuator: a saturating, rate-limited actuator of a simulation.")
      .def(py::init([](double u_min, double u_max, double du_max, bool feedback) {
             return Actuator{u_min, u_max, du_max, feedback};
           }),
           py::arg("u_min"), py::arg("u_max"), py::arg("du_max"), py::arg("feedback"))
      .def_readonly("u_min", &Actuator::u_min)
      .def_readonly("u_max", &Actuator::u_max)
      .def_readonly("du_max", &Actuator::du_max)
      .def_readonly("feedback", &Actuator::feedback)
      .def("check", &Actuator::check);

  using Rls = ipilc::RlsSettings<double>;
  py::class_<Rls>(m, "RlsSettings", "ipilc::RlsSettings: forgetting, initial_covariance, min_information.")
      .def(py::init([](double forgetting, double initial_covariance, double min_information) {
             return Rls{forgetting, initial_covariance, min_information};
           }),
           py::arg("forgetting") = ipilc::Defaults::forgetting,
           py::arg("initial_covariance") = ipilc::Defaults::initial_covariance,
           py::arg("min_information") = ipilc::Defaults::min_information)
      .def_readonly("forgetting", &Rls::forgetting)
      .def_readonly("initial_covariance", &Rls::initial_covariance)
      .def_readonly("min_information", &Rls::min_information)
      .def("check", &Rls::check);
}

}  // namespace ipilc_py
