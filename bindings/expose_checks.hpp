// _core.Status, _core.message and the core's checks of signals and batch memory, so that Python asks
// the core (the one owner of the rules) instead of writing the rules again (the checks of the core's
// types are their check(): expose_types.hpp); _core.defaults and limits; one sample's QP.
#pragma once

#include "common.hpp"

namespace ipilc_py {

inline void expose_checks(py::module_& m) {
  py::enum_<ipilc::Status>(m, "Status", "What a check of the C++ core found (ipilc::Status).")
      .value("ok", ipilc::Status::ok)
      .value("bad_size", ipilc::Status::bad_size)
      .value("model_order", ipilc::Status::model_order)
      .value("a_not_finite", ipilc::Status::a_not_finite)
      .value("b_not_finite", ipilc::Status::b_not_finite)
      .value("b_all_zero", ipilc::Status::b_all_zero)
      .value("horizon", ipilc::Status::horizon)
      .value("q_not_spd", ipilc::Status::q_not_spd)
      .value("s_not_spd", ipilc::Status::s_not_spd)
      .value("delay", ipilc::Status::delay)
      .value("gains_overflow", ipilc::Status::gains_overflow)
      .value("gains_singular", ipilc::Status::gains_singular)
      .value("task_length", ipilc::Status::task_length)
      .value("times", ipilc::Status::times)
      .value("targets", ipilc::Status::targets)
      .value("batch_size", ipilc::Status::batch_size)
      .value("reference", ipilc::Status::reference)
      .value("memory", ipilc::Status::memory)
      .value("disturbance", ipilc::Status::disturbance)
      .value("lambda0", ipilc::Status::lambda0)
      .value("learning_gain", ipilc::Status::learning_gain)
      .value("noise", ipilc::Status::noise)
      .value("no_undo", ipilc::Status::no_undo)
      .value("adaptation", ipilc::Status::adaptation)
      .value("divergence", ipilc::Status::divergence)
      .value("bound_length", ipilc::Status::bound_length)
      .value("amplitude_bounds", ipilc::Status::amplitude_bounds)
      .value("rate_bound", ipilc::Status::rate_bound)
      .value("increment_bound", ipilc::Status::increment_bound)
      .value("actuator", ipilc::Status::actuator)
      .value("applied", ipilc::Status::applied)
      .value("unbounded", ipilc::Status::unbounded)
      .value("diverging", ipilc::Status::diverging)
      .value("not_ready", ipilc::Status::not_ready)
      .value("batch_open", ipilc::Status::batch_open)
      .value("no_batch", ipilc::Status::no_batch)
      .value("batch_over", ipilc::Status::batch_over)
      .value("batch_incomplete", ipilc::Status::batch_incomplete)
      .value("rising", ipilc::Status::rising)
      .value("stalled", ipilc::Status::stalled)
      .value("supervision", ipilc::Status::supervision)
      .value("channels", ipilc::Status::channels)
      .value("unreachable", ipilc::Status::unreachable)
      .value("points", ipilc::Status::points)
      .value("output_bounds", ipilc::Status::output_bounds)
      .value("output_room", ipilc::Status::output_room);
  m.def("message", &ipilc::message, py::arg("status"), "The core's text of the rule behind a Status.");
  m.def(
      "check_range",
      [](ipilc::Status what, const Array<double>& x, Index s) {
        return ipilc::check_range(what, x.data(), x.size(), s);
      },
      py::arg("what"), py::arg("x"), py::arg("s"),
      "check_range: `what` unless every value is finite and at most signal_limit(s) in magnitude.");
  m.def(
      "check_memory",
      [](Array<double> y, Array<double> u, Index s) {
        expect(y, 1, "y");
        expect(u, 1, "u");
        const Index T = u.shape(0);
        if (y.shape(0) != T + 1) return ipilc::Status::batch_size;
        const ipilc::Batch<double> batch(const_cast<double*>(y.data()), const_cast<double*>(u.data()), nullptr,
                                         T);  // check_memory only reads
        return batch.check_memory(ipilc::Task<double>{nullptr, nullptr, s, T});
      },
      py::arg("y"), py::arg("u"), py::arg("s"),
      "Batch::check_memory: the rule on a recorded or restored batch y(.,k-1), u(.,k-1).");
  m.def(
      "setup_cost",
      [](Index n, Index m, Index N, Index M, Index T, bool full, Index ny, Index nu) {
        const ipilc::Cost c = ipilc::setup_cost(n, m, N, M, T, full, ny, nu);
        return py::make_tuple(c.values, c.work);
      },
      py::arg("n"), py::arg("m"), py::arg("N"), py::arg("M"), py::arg("T"), py::arg("full"), py::arg("ny") = 1,
      py::arg("nu") = 1, "ipilc::setup_cost: (values the gains allocate, multiply-adds of computing them).");
  m.attr("long_work") = ipilc::long_work;
  m.def("step_cost", &ipilc::step_cost, py::arg("n"), py::arg("m"), py::arg("N"), py::arg("M"), py::arg("bounded"),
        py::arg("ny") = 1, py::arg("nu") = 1, "ipilc::step_cost: the multiply-adds of one step at most.");
  m.def("signal_limit", &ipilc::signal_limit<double>, py::arg("s"),
        "signal_limit: the largest magnitude of a target, reference, output or disturbance (double).");
  m.def(
      "sample_qp",
      [](const Array<double>& W, const Array<double>& vstar, const Array<double>& up, const py::object& u_last,
         const ConstraintsData<double>& data, Index nu, const py::object& outputs) -> py::tuple {
        // One sample's QP (detail/qp.hpp), as the step solves it: t = 0, the bounds given over its
        // M_t rows of nu inputs (1, nu or M_t nu values, time-major); V time-major, M_t nu moves.
        // outputs: None, or the output rows (G, f, lo, hi) as QpLimiter forms them (OutputRows:
        // each row with a finite bound and a nonzero G row).
        const MatrixX<double> w = to_matrix(W, "W");
        const Index nv = w.rows(), Mt = nu >= 1 ? nv / nu : 0;
        ipilc::Vector<double> x = to_vector(vstar, "vstar");
        const Array<double> given_last = Array<double>::ensure(u_last);  // a float, or nu values
        if (!given_last) throw py::type_error("u_last must be real numbers");
        const ipilc::Vector<double> last =
            Eigen::Map<const ipilc::Vector<double>>(given_last.data(), given_last.size());
        if (nu < 1 || Mt < 1 || Mt * nu != nv || w.cols() != nv || x.size() != nv || up.size() != nv ||
            last.size() != nu)
          throw py::value_error("W must be (M nu) square, vstar and up of M nu values, u_last of nu");
        const ipilc::Constraints<double> c = data.constraints();
        raise_if(c.check(Mt, nu));
        Eigen::LLT<MatrixX<double>> llt(w);
        if (llt.info() != Eigen::Success) raise_if(ipilc::Status::gains_singular);
        MatrixX<double> J(nv, nv);
        ipilc::inverse_factor(llt, J);  // as Gains::compute
        const ipilc::Limits<double> limits(c, nu);
        const auto solve = [&](auto& qp, const auto& u_last) {
          qp.reserve(Mt, nu);
          const ipilc::QpOutcome o = qp.solve(limits, 0, Mt, up.data(), u_last, J, x);
          ipilc::Vector<double> u0(nu);
          for (Index i = 0; i < nu; ++i) u0[i] = o.untouched ? up.data()[i] + x[i] : qp.clamp(up.data()[i] + x[i], i);
          const py::object first = nu == 1 ? py::object(py::float_(u0[0])) : py::object(py::cast(u0));
          return py::make_tuple(x, int(o.kept), o.iterations, o.solved, first, o.soft);
        };
        if (!outputs.is_none()) {  // room for the rows: the dynamic instantiation with output rows
          const auto rows = outputs.cast<std::tuple<Array<double>, Array<double>, Array<double>, Array<double>>>();
          const MatrixX<double> g = to_matrix(std::get<0>(rows), "G");
          const ipilc::Vector<double> f = to_vector(std::get<1>(rows), "f"), lo = to_vector(std::get<2>(rows), "lo"),
                                      hi = to_vector(std::get<3>(rows), "hi");
          const Index nr = g.rows();
          if (g.cols() != nv || f.size() != nr || lo.size() != nr || hi.size() != nr)
            throw py::value_error("outputs: G must have M nu columns, f, lo and hi one value per row of G");
          ipilc::SampleQp<double, ipilc::Dynamic, ipilc::Dynamic, ipilc::Dynamic> qp;
          qp.reserve(Mt, nu, nr);
          auto& out = qp.outputs();
          out.g.topRows(nr) = g;
          out.f.head(nr) = f;
          out.lo.head(nr) = lo;
          out.hi.head(nr) = hi;
          out.rows = nr;
          const ipilc::QpOutcome o = qp.solve(limits, 0, Mt, up.data(), last.data(), J, x);
          return py::make_tuple(x, int(o.kept), o.iterations, o.solved, py::none(), o.soft);
        }
        if (nu == 1) {  // the SISO step's own instantiation
          ipilc::SampleQp<double> qp;
          return solve(qp, last[0]);
        }
        ipilc::SampleQp<double, ipilc::Dynamic, ipilc::Dynamic> qp;
        return solve(qp, last.data());
      },
      py::arg("W"), py::arg("vstar"), py::arg("up"), py::arg("u_last"), py::arg("constraints"), py::arg("nu") = 1,
      py::arg("outputs") = py::none(),
      "SampleQp::solve on one sample of nu inputs: returns (V, kept, iterations, solved, u0 clamped: a float, "
      "or nu values; None with outputs, soft: the output rows were solved soft). outputs: None, or the "
      "output rows (G, f, lo, hi) of OutputRows.");
  py::dict defaults;
  defaults["N"] = ipilc::Defaults::N;
  defaults["M"] = ipilc::Defaults::M;
  defaults["Q"] = ipilc::Defaults::Q;
  defaults["S"] = ipilc::Defaults::S;
  defaults["lambda0"] = ipilc::Defaults::lambda0;
  defaults["gamma"] = ipilc::Defaults::gamma;
  defaults["forgetting"] = ipilc::Defaults::forgetting;
  defaults["initial_covariance"] = ipilc::Defaults::initial_covariance;
  defaults["min_information"] = ipilc::Defaults::min_information;
  defaults["divergence"] = ipilc::Defaults::divergence;
  defaults["window"] = ipilc::Defaults::window;
  defaults["tolerance"] = ipilc::Defaults::tolerance;
  defaults["growth"] = ipilc::Defaults::growth;
  m.attr("defaults") = defaults;
  m.attr("max_N") = ipilc::max_N;
  m.attr("max_M") = ipilc::max_M;
  m.attr("max_T") = ipilc::max_T;
}

}  // namespace ipilc_py
