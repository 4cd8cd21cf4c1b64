// Shared by the expose_*.hpp files: NumPy arrays in, core objects out, a core Status as ValueError.
#pragma once

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <initializer_list>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "ipilc.hpp"

namespace ipilc_py {

namespace py = pybind11;
using ipilc::Index;

template <class Scalar>
using Array = py::array_t<Scalar, py::array::c_style | py::array::forcecast>;

// For a type that holds Python objects (pybind11's own are hidden in the module; GCC warns
// otherwise).
#if defined(__GNUC__)
#define IPILC_PY_HIDDEN __attribute__((visibility("hidden")))
#else
#define IPILC_PY_HIDDEN
#endif

// A core Status other than ok as a ValueError with the core's own message: the rules and their
// words live in the core (ipilc::message), the bindings only carry them.
inline void raise_if(ipilc::Status s) {
  if (s != ipilc::Status::ok) throw py::value_error(ipilc::message(s));
}

// A call out of the order the core rules on (Controller::expect): RuntimeError, naming the call.
inline void raise_out_of_order(const char* call, ipilc::Status s) {
  if (s != ipilc::Status::ok) throw std::runtime_error(std::string(call) + ": " + ipilc::message(s));
}

// A C-contiguous array of the given dimension, or ValueError naming the parameter.
template <class Scalar>
Array<Scalar> expect(const Array<Scalar>& x, int ndim, const char* name) {
  if (x.ndim() != ndim)
    throw py::value_error(std::string(name) + " must have " + std::to_string(ndim) + " dimension(s)");
  return x;
}

template <class Scalar>
ipilc::Vector<Scalar> to_vector(const Array<Scalar>& x, const char* name) {
  expect(x, 1, name);
  return Eigen::Map<const ipilc::Vector<Scalar>>(x.data(), x.shape(0));
}

template <class Scalar>
using MatrixX = Eigen::Matrix<Scalar, ipilc::Dynamic, ipilc::Dynamic>;

template <class Scalar>
MatrixX<Scalar> to_matrix(const Array<Scalar>& x, const char* name) {
  expect(x, 2, name);
  using RowMajor = Eigen::Matrix<Scalar, ipilc::Dynamic, ipilc::Dynamic, Eigen::RowMajor>;
  return Eigen::Map<const RowMajor>(x.data(), x.shape(0), x.shape(1));
}

// An optional array argument (None: absent) of the given shape, or ValueError naming it.
template <class Scalar>
std::optional<Array<Scalar>> optional_array(const py::object& x, std::initializer_list<Index> shape, const char* name) {
  if (x.is_none()) return std::nullopt;
  Array<Scalar> a = Array<Scalar>::ensure(x);
  if (!a) throw py::value_error(std::string(name) + " must be a numeric array or None");
  bool same = a.ndim() == py::ssize_t(shape.size());
  for (size_t i = 0; same && i < shape.size(); ++i) same = a.shape(py::ssize_t(i)) == *(shape.begin() + i);
  if (!same) {
    std::string s;
    for (Index d : shape) s += (s.empty() ? "" : ", ") + std::to_string(d);
    throw py::value_error(std::string(name) + " must have shape (" + s + ")");
  }
  return a;
}

// optional_array in the precision of a run: a double array cast here (to the nearest, an overflow to
// inf, which the core's checks then refuse), not by NumPy, which warns on the overflow.
template <class Scalar>
std::optional<Array<Scalar>> in_precision(const py::object& x, std::initializer_list<Index> shape, const char* name) {
  std::optional<Array<double>> given = optional_array<double>(x, shape, name);
  if constexpr (std::is_same<Scalar, double>::value) {
    return given;
  } else {
    if (!given) return std::nullopt;
    Array<Scalar> out(std::vector<py::ssize_t>(given->shape(), given->shape() + given->ndim()));
    std::transform(given->data(), given->data() + given->size(), out.mutable_data(),
                   [](double v) { return static_cast<Scalar>(v); });
    return out;
  }
}

// initial_batch (u0 of T values, y0 of T+1), or neither: iteration 0 from rest.
template <class Scalar>
struct InitialBatch {
  std::optional<Array<Scalar>> u0, y0;
  InitialBatch(const py::object& u0_in, const py::object& y0_in, Index T)
      : u0(in_precision<Scalar>(u0_in, {T}, "initial_batch u0")),
        y0(in_precision<Scalar>(y0_in, {T + 1}, "initial_batch y0")) {
    if (bool(u0) != bool(y0)) throw py::value_error("initial_batch needs both u0 and y0");
  }
  ipilc::Start start() const { return u0 ? ipilc::Start::memory : ipilc::Start::rest; }
};

// Critical times as C ints; one outside int's range breaks the core's rule on times.
inline std::vector<int> to_times(const Array<long long>& times) {
  expect(times, 1, "times");
  std::vector<int> out(static_cast<size_t>(times.shape(0)));
  for (Index i = 0; i < times.shape(0); ++i) {
    const long long t = times.data()[i];
    if (t < std::numeric_limits<int>::min() || t > std::numeric_limits<int>::max()) raise_if(ipilc::Status::times);
    out[static_cast<size_t>(i)] = static_cast<int>(t);
  }
  return out;
}

// A task and the storage its ipilc::Task views (times as C ints, targets in Scalar): _core.Task
// (double), and its copy in the precision of a run.
// With ny outputs: the output of each point too (ordered by time, then output), and ny.
template <class Scalar>
struct TaskData {
  std::vector<int> times;
  ipilc::Vector<Scalar> values;
  Index T;
  std::vector<int> outputs;  // empty: SISO (every point on output 0)
  Index ny = 1;
  TaskData(std::vector<int> times_in, ipilc::Vector<Scalar> values_in, Index T_, std::vector<int> outputs_in = {},
           Index ny_ = 1)
      : times(std::move(times_in)), values(std::move(values_in)), T(T_), outputs(std::move(outputs_in)), ny(ny_) {}
  TaskData(const Array<long long>& times_in, const Array<Scalar>& values_in, Index T_,
           const py::object& outputs_in = py::none(), Index ny_ = 1)
      : TaskData(to_times(times_in), to_vector(values_in, "values"), T_) {
    if (values.size() != Index(times.size())) throw py::value_error("values must have one entry per time");
    ny = ny_;
    if (!outputs_in.is_none()) {
      outputs = to_times(Array<long long>::ensure(outputs_in));
      if (outputs.size() != times.size()) throw py::value_error("outputs must have one entry per time");
    }
  }
  ipilc::Task<Scalar> task() const {
    return {times.data(), values.data(), Index(times.size()), T, outputs.empty() ? nullptr : outputs.data(), ny};
  }
  template <class To>
  TaskData<To> as() const {
    return {times, values.template cast<To>(), T, outputs, ny};
  }
};

// The limits (conventions §10): u_min, u_max, du_max, v_max, y_min, y_max, each absent, 1 value,
// one per channel or one per channel and sample (time-major), which the core's Constraints views:
// _core.Constraints (double), and its copy in the precision of a run.
template <class Scalar>
struct ConstraintsData {
  std::optional<ipilc::Vector<Scalar>> x[6];
  ConstraintsData() = default;
  ConstraintsData(const py::object& u_min, const py::object& u_max, const py::object& du_max, const py::object& v_max,
                  const py::object& y_min, const py::object& y_max) {
    const py::object* given[6] = {&u_min, &u_max, &du_max, &v_max, &y_min, &y_max};
    const char* names[6] = {"u_min", "u_max", "du_max", "v_max", "y_min", "y_max"};
    for (size_t i = 0; i < 6; ++i)
      if (!given[i]->is_none()) x[i] = to_vector(Array<Scalar>::ensure(*given[i]), names[i]);
  }
  ipilc::Constraints<Scalar> constraints() const {
    const auto view = [](const std::optional<ipilc::Vector<Scalar>>& a) {
      return a ? ipilc::Bound<Scalar>{a->data(), a->size()} : ipilc::Bound<Scalar>{};
    };
    return {view(x[0]), view(x[1]), view(x[2]), view(x[3]), view(x[4]), view(x[5])};
  }
  // In the precision of a run, each bound rounded inward (ipilc::bound_in). ValueError where u_min
  // and u_max admit no value of To at all (an input pinned at a value To cannot hold).
  template <class To>
  ConstraintsData<To> as() const {
    ConstraintsData<To> out;
    for (size_t i = 0; i < 6; ++i) {
      if (!x[i]) continue;
      out.x[i] = x[i]->unaryExpr([i](Scalar v) { return ipilc::bound_in<To>(v, int(i)); });
    }
    if (x[0] && x[1]) {  // (sizes other than 1 and T are the core's to refuse: Status::bound_length)
      const Index na = x[0]->size(), nb = x[1]->size(), n = std::max(na, nb);
      for (Index t = 0; (na == 1 || na == n) && (nb == 1 || nb == n) && t < n; ++t) {
        const Index a = na == 1 ? 0 : t, b = nb == 1 ? 0 : t;
        if ((*x[0])[a] <= (*x[1])[b] && !((*out.x[0])[a] <= (*out.x[1])[b])) {
          char text[200];
          std::snprintf(text, sizeof text, "u_min = %.17g and u_max = %.17g at sample %ld", double((*x[0])[a]),
                        double((*x[1])[b]), long(t));
          throw py::value_error(std::string(text) +
                                " admit no input in single precision: give bounds that float32 holds, or run in "
                                "double");
        }
      }
    }
    return out;
  }
};

// The core's value types in the precision of a run (a float32 run of _core's double objects):
// every value rounded to the nearest, then checked by the core in that precision.
template <class To>
ipilc::Carima<To> as(const ipilc::Carima<double>& m) {
  return {m.a.cast<To>(), m.b.cast<To>()};
}
template <class To>
ipilc::Tuning<To> as(const ipilc::Tuning<double>& t) {
  return {t.Q.cast<To>(), t.S.cast<To>(), To(t.gamma)};
}
template <class To>
ipilc::Settings<To> as(const ipilc::Settings<double>& s) {
  return {s.reference, To(s.lambda0), s.start, To(s.divergence), s.window, To(s.tolerance), To(s.growth)};
}
template <class To>
ipilc::RlsSettings<To> as(const ipilc::RlsSettings<double>& r) {
  return {To(r.forgetting), To(r.initial_covariance), To(r.min_information)};
}
template <class To>
ipilc::Actuator<To> as(const ipilc::Actuator<double>& a) {
  return {To(a.u_min), To(a.u_max), To(a.du_max), a.feedback};
}

// The multivariable instantiations (docs/mimo.md): every size Dynamic, ny and nu too.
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

// T before anything is sized from it (the core's rule, checked again by Task::check).
inline void check_length(Index T) { raise_if(ipilc::check_length(T)); }

}  // namespace ipilc_py
