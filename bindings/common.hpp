// Shared by the expose_*.hpp files: NumPy arrays in, core objects out, a core Status as ValueError.
#pragma once

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <limits>
#include <string>
#include <vector>

#include "ipilc.hpp"

namespace ipilc_py {

namespace py = pybind11;
using ipilc::Index;

template <class Scalar>
using Array = py::array_t<Scalar, py::array::c_style | py::array::forcecast>;

inline void raise_if(ipilc::Status s, const char* what) {
  if (s != ipilc::Status::ok) throw py::value_error(std::string(what) + ": " + ipilc::message(s));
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
ipilc::Carima<Scalar> to_model(const Array<Scalar>& a, const Array<Scalar>& b, const char* name) {
  ipilc::Carima<Scalar> model{to_vector(a, "a"), to_vector(b, "b")};
  raise_if(model.check(), name);
  return model;
}

// Gains of the dynamic-size controller from (a, b, Q, S).
template <class Scalar>
ipilc::Gains<Scalar> to_gains(const Array<Scalar>& a, const Array<Scalar>& b, const Array<Scalar>& Q,
                              const Array<Scalar>& S) {
  const ipilc::Carima<Scalar> model = to_model(a, b, "model");
  const ipilc::Tuning<Scalar> tuning{to_matrix(Q, "Q"), to_matrix(S, "S")};
  ipilc::Gains<Scalar> gains;
  raise_if(gains.compute(model, tuning), "tuning");
  return gains;
}

inline std::vector<int> to_times(const Array<long long>& times) {
  expect(times, 1, "times");
  for (Index i = 0; i < times.shape(0); ++i)
    if (times.data()[i] < 1 || times.data()[i] > std::numeric_limits<int>::max())
      throw py::value_error("times must lie in 1..T");
  return std::vector<int>(times.data(), times.data() + times.shape(0));
}

// T >= 1 read from a reference of length T+1, before anything is sized from it.
inline Index batch_length(Index reference_length) {
  if (reference_length < 2) throw py::value_error("initial_reference must have length T+1 with T >= 1");
  return reference_length - 1;
}

}  // namespace ipilc_py
