// _core.batch_map: the batch-to-batch map of the error, computed by the core's own controller
// (ipilc.analysis builds the convergence certificate from it).
#pragma once

#include <pybind11/complex.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "common.hpp"
#include "expose_mimo.hpp"

namespace ipilc_py {

// Each row of E as e_k of one batch from rest (ipilc::map_batch): the row of the result is
// e_{k+1} = W e_k, and the row of "inputs" the increment U e_k. Returns both and each row's faults. The task's targets
// play no part (the reference carries e_k), GIL released.
inline py::dict batch_map(const ipilc::Carima<double>& model, const ipilc::Tuning<double>& tuning,
                          const TaskData<double>& task_in, const ipilc::Settings<double>& settings,
                          const ipilc::Carima<double>& plant_model, const Array<double>& E) {
  expect(E, 2, "E");
  const Index rows = E.shape(0), T = E.shape(1);
  check_length(T);
  raise_if(plant_model.check());
  if (task_in.T != T) throw py::value_error("E must have T columns, the task's T");
  TaskData<double> task = task_in;
  task.values.setZero();  // the reference carries e_k
  ipilc::Vector<double> y(T + 1), u(T), r = ipilc::Vector<double>::Zero(T + 1);
  Array<double> out({rows, T}), inputs({rows, T});
  py::array_t<Index> faults(rows);
  ipilc::Status status;
  {
    py::gil_scoped_release release;
    ipilc::Controller<double> ctl;
    ipilc::CarimaPlant<double> plant(plant_model);
    ipilc::Settings<double> s = settings;
    s.start = ipilc::Start::rest;
    status = ctl.setup(model, tuning, task.task(), ipilc::Batch<double>(y.data(), u.data(), r.data(), T), s);
    for (Index i = 0; status == ipilc::Status::ok && i < rows; ++i)
      faults.mutable_data()[i] =
          ipilc::map_batch(ctl, plant, E.data() + i * T, out.mutable_data() + i * T, inputs.mutable_data() + i * T);
  }
  raise_if(status);
  py::dict d;
  d["map"] = out;
  d["inputs"] = inputs;
  d["faults"] = faults;
  return d;
}

// batch_map for ny outputs and nu inputs, with the multivariable controller (conventions §9; docs/tuning.md's
// MIMO section): each row of E is e_k over t = 1..T, time-major (e(t)_j at (t-1) ny + j: T ny values); the
// rows of "map" are e_{k+1} = W e_k alike and those of "inputs" U e_k (T nu values, u(t)_i at t nu + i).
// lambda0s: one rate per output (None: settings.lambda0 for all). GIL released.
inline py::dict batch_map_mimo(const MimoModel& model, const ipilc::Tuning<double>& tuning,
                               const TaskData<double>& task_in, const ipilc::Settings<double>& settings,
                               const MimoModel& plant_model, const Array<double>& E, const py::object& lambda0s_in) {
  expect(E, 2, "E");
  raise_if(model.check());
  raise_if(plant_model.check());
  const Index p = model.outputs(), q = model.inputs(), T = task_in.T, rows = E.shape(0);
  check_length(T);
  if (plant_model.outputs() != p || plant_model.inputs() != q || task_in.ny != p) raise_if(ipilc::Status::channels);
  if (E.shape(1) != T * p) throw py::value_error("E must have T ny columns, the task's T times the outputs");
  const auto lambdas = in_precision<double>(lambda0s_in, {p}, "lambda0");
  TaskData<double> task = task_in;
  task.values.setZero();  // the reference carries e_k
  ipilc::Vector<double> y((T + 1) * p), u(T * q), r = ipilc::Vector<double>::Zero((T + 1) * p);
  Array<double> out({rows, T * p}), inputs({rows, T * q});
  py::array_t<Index> faults(rows);
  ipilc::Status status;
  {
    py::gil_scoped_release release;
    MimoController<double> ctl;
    ipilc::CarimaPlant<double, D, D, D, D> plant(plant_model);
    ipilc::Settings<double> s = settings;
    s.start = ipilc::Start::rest;
    s.lambda0s = lambdas ? lambdas->data() : nullptr;  // read at setup
    status = ctl.setup(model, {tuning.Q, tuning.S, tuning.gamma}, task.task(),
                       ipilc::Batch<double>(y.data(), u.data(), r.data(), T, ipilc::Channels{p, q}), s);
    for (Index i = 0; status == ipilc::Status::ok && i < rows; ++i)
      faults.mutable_data()[i] = ipilc::map_batch(ctl, plant, E.data() + i * T * p, out.mutable_data() + i * T * p,
                                                  inputs.mutable_data() + i * T * q);
  }
  raise_if(status);
  py::dict d;
  d["map"] = out;
  d["inputs"] = inputs;
  d["faults"] = faults;
  return d;
}

// LAPACK's dgeev and dgesdd, the ones SciPy links (scipy.linalg.cython_lapack exports their
// addresses as capsules): the same balanced, permuted eigensolver NumPy calls, but called here with
// the GIL released, so that certificates computed on a thread pool run at once.
using Dgeev = void(char*, char*, int*, double*, int*, double*, double*, double*, int*, double*, int*, double*, int*,
                   int*);
using Dgesdd = void(char*, int*, int*, double*, int*, double*, double*, int*, double*, int*, double*, int*, int*, int*);

template <class F>
F* scipy_lapack(const char* name) {
  const py::object capi = py::module_::import("scipy.linalg.cython_lapack").attr("__pyx_capi__");
  PyObject* capsule = py::object(capi[name]).ptr();
  void* f = PyCapsule_GetPointer(capsule, PyCapsule_GetName(capsule));
  if (!f) throw py::error_already_set();
  return reinterpret_cast<F*>(f);
}

// The eigenvalues of a square W and its largest singular value (||W||_2), by LAPACK (dgeev, dgesdd)
// without the GIL. W is read row-major, which LAPACK sees as W': the same eigenvalues and singular
// values. W is first scaled by a power of 2 to a largest entry in [1, 2) and the results scaled back,
// exactly: SciPy's dgeev is wrong when every entry is beyond about 1e+-138 (NumPy's is not).
// ValueError if W is not square and finite, or LAPACK reports a failure.
inline py::dict spectrum(const Array<double>& W) {
  expect(W, 2, "W");
  if (W.shape(0) != W.shape(1) || W.shape(0) < 1) throw py::value_error("W must be square");
  const Index n = W.shape(0);
  if (n > 46340) throw py::value_error("W is too large for LAPACK's int sizes");
  if (!Eigen::Map<const ipilc::Vector<double>>(W.data(), n * n).allFinite()) throw py::value_error("W must be finite");
  Dgeev* dgeev = scipy_lapack<Dgeev>("dgeev");
  Dgesdd* dgesdd = scipy_lapack<Dgesdd>("dgesdd");
  Eigen::VectorXcd eigenvalues(n);
  double norm = 0;
  int info_eig = 0, info_svd = 0;
  {
    py::gil_scoped_release release;
    int N = int(n), lwork = -1, one = 1;
    char no = 'N';
    const size_t count = static_cast<size_t>(n);
    std::vector<double> a(W.data(), W.data() + n * n), wr(count), wi(count), sv(count);
    double largest = 0;
    for (double x : a) largest = std::max(largest, std::abs(x));
    const int exponent = largest > 0 ? std::ilogb(largest) : 0;
    for (double& x : a) x = std::ldexp(x, -exponent);
    const std::vector<double> scaled = a;
    double query = 0, dummy = 0;
    dgeev(&no, &no, &N, a.data(), &N, wr.data(), wi.data(), &dummy, &one, &dummy, &one, &query, &lwork, &info_eig);
    lwork = int(query);
    std::vector<double> work(size_t(lwork > 1 ? lwork : 1));
    dgeev(&no, &no, &N, a.data(), &N, wr.data(), wi.data(), &dummy, &one, &dummy, &one, work.data(), &lwork, &info_eig);
    for (size_t i = 0; i < count; ++i)
      eigenvalues[Index(i)] = std::complex<double>(std::ldexp(wr[i], exponent), std::ldexp(wi[i], exponent));
    a = scaled;
    std::vector<int> iwork(8 * count);
    lwork = -1;
    dgesdd(&no, &N, &N, a.data(), &N, sv.data(), &dummy, &one, &dummy, &one, &query, &lwork, iwork.data(), &info_svd);
    lwork = int(query);
    work.assign(size_t(lwork > 1 ? lwork : 1), 0.0);
    dgesdd(&no, &N, &N, a.data(), &N, sv.data(), &dummy, &one, &dummy, &one, work.data(), &lwork, iwork.data(),
           &info_svd);
    norm = std::ldexp(sv[0], exponent);
  }
  if (info_eig != 0) throw py::value_error("LAPACK dgeev failed on W (info " + std::to_string(info_eig) + ")");
  if (info_svd != 0) throw py::value_error("LAPACK dgesdd failed on W (info " + std::to_string(info_svd) + ")");
  py::dict d;
  d["eigenvalues"] = eigenvalues;
  d["norm"] = norm;
  return d;
}

inline void expose_analysis(py::module_& m) {
  m.def("spectrum", &spectrum, py::arg("W"), "Eigenvalues and largest singular value of a square W.");
  m.def("batch_map", &batch_map, py::arg("model"), py::arg("tuning"), py::arg("task"), py::arg("settings"),
        py::arg("plant"), py::arg("E"),
        "Each row e of E as e_k of one batch from rest; returns e_{k+1} = W e in each row.");
  m.def("batch_map_mimo", &batch_map_mimo, py::arg("model"), py::arg("tuning"), py::arg("task"), py::arg("settings"),
        py::arg("plant"), py::arg("E"), py::arg("lambda0s") = py::none(),
        "batch_map with ny outputs and nu inputs: rows of E (T ny values, time-major) as e_k; returns e_{k+1} = W e "
        "(T ny) and U e (T nu) in each row.");
}

}  // namespace ipilc_py
