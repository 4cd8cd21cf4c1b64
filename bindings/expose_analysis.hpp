// _core.batch_map: the batch-to-batch map of the error, computed by the core's own controller
// (ipilc.analysis builds the convergence certificate from it).
#pragma once

#include <pybind11/complex.h>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include "common.hpp"

namespace ipilc_py {

// Without noise, disturbance or faults, and from rest, a batch is linear in e_k = r(.,k) - y(.,k-1)
// over t = 1..T, and so is e_{k+1} = r(.,k+1) - y(.,k): e_{k+1} = W e_k (docs/tuning.md). Each row of
// E is run as e_k: the batch memory holds u(.,k-1) = y(.,k-1) = 0 and r(.,k) = [0, e_k] (the critical
// entries of r are e_k's, as the targets would be); the row of the result is e_{k+1}. So W comes
// from the step itself, never from the lifted plant (which overflows on unstable plants). Returns the
// map (rows) and each row's faults (then that row is not linear). GIL released.
inline py::dict batch_map(const Array<double>& a, const Array<double>& b, const Array<double>& Q,
                          const Array<double>& S, double gamma, const Array<long long>& times,
                          const std::string& reference, double lambda0, const Array<double>& plant_a,
                          const Array<double>& plant_b, const Array<double>& E) {
  expect(E, 2, "E");
  const Index rows = E.shape(0), T = E.shape(1);
  check_length(T);
  const ipilc::Carima<double> model = to_model(a, b), plant_model = to_model(plant_a, plant_b);
  raise_if(plant_model.check());
  const ipilc::Tuning<double> tuning = to_tuning(Q, S, gamma);
  Array<double> zeros(times.ndim() == 1 ? times.shape(0) : 0);
  std::fill(zeros.mutable_data(), zeros.mutable_data() + zeros.size(), 0.0);
  const TaskData<double> task(times, zeros, T);
  const ipilc::ReferenceMode mode = to_mode(reference);
  ipilc::Vector<double> y(T + 1), u(T), r = ipilc::Vector<double>::Zero(T + 1);
  Array<double> out({rows, T});
  py::array_t<Index> faults(rows);
  ipilc::Status status;
  {
    py::gil_scoped_release release;
    ipilc::Controller<double> ctl;
    ipilc::CarimaPlant<double> plant(plant_model);
    const ipilc::Batch<double> batch(y.data(), u.data(), r.data(), T);
    status = ctl.setup(model, tuning, task.task(), batch, mode, lambda0);
    for (Index i = 0; status == ipilc::Status::ok && i < rows; ++i) {
      y.setZero();
      u.setZero();
      r[0] = 0;
      r.tail(T) = Eigen::Map<const ipilc::Vector<double>>(E.data() + i * T, T);
      ctl.begin_batch();
      plant.reset();
      for (Index t = 0; t < T; ++t) plant.input(ctl.step(plant.output(0.0)));
      ctl.end_batch(plant.output(0.0));
      faults.mutable_data()[i] = ctl.faults();
      Eigen::Map<ipilc::Vector<double>>(out.mutable_data() + i * T, T) = r.tail(T) - y.tail(T);
    }
  }
  raise_if(status);
  py::dict d;
  d["map"] = out;
  d["faults"] = faults;
  return d;
}

// Balancing, as LAPACK's dgebal does before its eigensolver (scaling only, after Parlett and
// Reinsch): A <- D^-1 A D, D a diagonal of powers of 2 that brings each row's and column's
// off-diagonal norms together. The eigenvalues do not change (and powers of 2 round nothing); the
// real Schur form of the balanced matrix is accurate where A is badly scaled, as the map of a plant
// with a large transient is (entries 1e20 apart): unbalanced, Eigen's solver is wrong there.
inline void balance(MatrixX<double>& A) {
  const Index n = A.rows();
  for (int sweep = 0; sweep < 100; ++sweep) {  // converges in a few sweeps; bounded regardless
    bool changed = false;
    for (Index i = 0; i < n; ++i) {
      const double c0 = A.col(i).cwiseAbs().sum() - std::abs(A(i, i));
      const double r = A.row(i).cwiseAbs().sum() - std::abs(A(i, i));
      if (c0 == 0 || r == 0) continue;
      double c = c0, f = 1;
      while (c < r / 2) {
        f *= 2;
        c *= 4;
      }
      while (c > r * 2) {
        f /= 2;
        c /= 4;
      }
      if ((c + r) / f < 0.95 * (c0 + r)) {  // scaling column i by f and row i by 1/f lowers their norm
        A.row(i) /= f;
        A.col(i) *= f;
        changed = true;
      }
    }
    if (!changed) return;
  }
}

// The eigenvalues of a square W (balanced first, then Eigen's real Schur form) and its largest
// singular value (||W||_2, divide-and-conquer SVD of W itself), GIL released: NumPy's and SciPy's
// LAPACK calls hold it, so a thread pool of certificates would run one at a time.
// tests/python/test_analysis.py checks both against NumPy. ValueError if W is not square and finite.
inline py::dict spectrum(const Array<double>& W) {
  expect(W, 2, "W");
  if (W.shape(0) != W.shape(1) || W.shape(0) < 1) throw py::value_error("W must be square");
  const MatrixX<double> A = to_matrix(W, "W");
  if (!A.allFinite()) throw py::value_error("W must be finite");
  Eigen::VectorXcd eigenvalues;
  double norm = 0;
  bool ok = false;
  {
    py::gil_scoped_release release;
    MatrixX<double> B = A;
    balance(B);
    const Eigen::EigenSolver<MatrixX<double>> es(B, /*computeEigenvectors=*/false);
    ok = es.info() == Eigen::Success;
    if (ok) eigenvalues = es.eigenvalues();
    const Eigen::BDCSVD<MatrixX<double>> svd(A);  // singular values only
    norm = svd.singularValues()(0);
  }
  if (!ok) throw py::value_error("the eigenvalues of W did not converge");
  py::dict d;
  d["eigenvalues"] = eigenvalues;
  d["norm"] = norm;
  return d;
}

inline void expose_analysis(py::module_& m) {
  m.def("spectrum", &spectrum, py::arg("W"), "Eigenvalues and largest singular value of a square W.");
  m.def("batch_map", &batch_map, py::arg("a"), py::arg("b"), py::arg("Q"), py::arg("S"), py::arg("gamma"),
        py::arg("times"), py::arg("reference"), py::arg("lambda0"), py::arg("plant_a"), py::arg("plant_b"),
        py::arg("E"), "Each row e of E as e_k of one batch from rest; returns e_{k+1} = W e in each row.");
}

}  // namespace ipilc_py
