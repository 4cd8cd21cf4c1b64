// Shared by the expose_*.hpp files: NumPy arrays in, core objects out, a core Status as ValueError.
#pragma once

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <initializer_list>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "ipilc.hpp"

namespace ipilc_py {

namespace py = pybind11;
using ipilc::Index;

template <class Scalar>
using Array = py::array_t<Scalar, py::array::c_style | py::array::forcecast>;

// A core Status other than ok as a ValueError with the core's own message: the rules and their
// words live in the core (ipilc::message), the bindings only carry them.
inline void raise_if(ipilc::Status s) {
  if (s != ipilc::Status::ok) throw py::value_error(ipilc::message(s));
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

template <class Scalar>
ipilc::Carima<Scalar> to_model(const Array<Scalar>& a, const Array<Scalar>& b) {
  return ipilc::Carima<Scalar>{to_vector(a, "a"), to_vector(b, "b")};
}

template <class Scalar>
ipilc::Tuning<Scalar> to_tuning(const Array<Scalar>& Q, const Array<Scalar>& S, Scalar gamma = Scalar(1)) {
  return ipilc::Tuning<Scalar>{to_matrix(Q, "Q"), to_matrix(S, "S"), gamma};
}

// An optional array argument (None: absent) of the given shape, or ValueError naming it.
template <class Scalar>
std::optional<Array<Scalar>> optional_array(const py::object& x, std::initializer_list<Index> shape,
                                            const char* name) {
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

// initial_batch (u0 of T values, y0 of T+1), or neither: iteration 0 from rest.
template <class Scalar>
struct InitialBatch {
  std::optional<Array<Scalar>> u0, y0;
  InitialBatch(const py::object& u0_in, const py::object& y0_in, Index T)
      : u0(optional_array<Scalar>(u0_in, {T}, "initial_batch u0")),
        y0(optional_array<Scalar>(y0_in, {T + 1}, "initial_batch y0")) {
    if (bool(u0) != bool(y0)) throw py::value_error("initial_batch needs both u0 and y0");
  }
  ipilc::Start start() const { return u0 ? ipilc::Start::memory : ipilc::Start::rest; }
};

// adapt: None, or (forgetting, initial_covariance, min_information) of ipilc::RlsSettings.
template <class Scalar>
std::optional<ipilc::RlsSettings<Scalar>> to_rls(const py::object& adapt) {
  if (adapt.is_none()) return std::nullopt;
  const py::tuple s = adapt.cast<py::tuple>();
  return ipilc::RlsSettings<Scalar>{s[0].cast<Scalar>(), s[1].cast<Scalar>(), s[2].cast<Scalar>()};
}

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

// A task and the storage it views (times as C ints, targets in Scalar).
template <class Scalar>
struct TaskData {
  std::vector<int> times;
  Array<Scalar> values;
  Index T;
  TaskData(const Array<long long>& times_in, const Array<Scalar>& values_in, Index T_)
      : times(to_times(times_in)), values(expect(values_in, 1, "values")), T(T_) {
    if (values.shape(0) != Index(times.size())) throw py::value_error("values must have one entry per time");
  }
  ipilc::Task<Scalar> task() const { return {times.data(), values.data(), Index(times.size()), T}; }
};

// The actuator limits (conventions §10): u_min, u_max, du_max, v_max, each None, or an array of 1
// (every sample) or T values (Python has coerced them); the core's Constraints views the arrays.
template <class Scalar>
struct ConstraintsData {
  std::optional<Array<Scalar>> x[4];
  explicit ConstraintsData(const py::tuple& bounds) {
    if (bounds.size() != 4) throw py::value_error("constraints: (u_min, u_max, du_max, v_max)");
    for (size_t i = 0; i < 4; ++i)
      if (!bounds[i].is_none()) x[i] = expect(Array<Scalar>::ensure(bounds[i]), 1, "a bound");
  }
  ipilc::Constraints<Scalar> constraints() const {
    const auto view = [](const std::optional<Array<Scalar>>& a) {
      return a ? ipilc::Bound<Scalar>{a->data(), a->shape(0)} : ipilc::Bound<Scalar>{};
    };
    return {view(x[0]), view(x[1]), view(x[2]), view(x[3])};
  }
};

// actuator: None, or (u_min, u_max, du_max, feedback) of ipilc::Actuator.
template <class Scalar>
std::optional<ipilc::Actuator<Scalar>> to_actuator(const py::object& actuator) {
  if (actuator.is_none()) return std::nullopt;
  const py::tuple a = actuator.cast<py::tuple>();
  const ipilc::Actuator<Scalar> out{a[0].cast<Scalar>(), a[1].cast<Scalar>(), a[2].cast<Scalar>(), a[3].cast<bool>()};
  raise_if(out.check());
  return out;
}

inline ipilc::ReferenceMode to_mode(const std::string& reference) {
  if (reference == "updating") return ipilc::ReferenceMode::updating;
  if (reference == "fixed") return ipilc::ReferenceMode::fixed;
  throw py::value_error("reference must be 'updating' or 'fixed'");
}

// T before anything is sized from it (the core's rule, checked again by Task::check).
inline void check_length(Index T) { raise_if(ipilc::check_length(T)); }

}  // namespace ipilc_py
