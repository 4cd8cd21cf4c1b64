// The initial reference r(.,1) through (0, y0) and the critical points (conventions §3), where y0 is
// y(0, 0), the first output of iteration 0: 0 from rest, the recorded one for an initial batch.
#pragma once

#include <cmath>

#include "ipilc/task.hpp"

namespace ipilc {

enum class InitialReference : int {
  smooth,  // half-cosine blend between consecutive points (zero slope at each), held after t_s
  linear,  // piecewise linear through (0, y0) and the points, held after t_s
  zero,    // y0 (zero from rest) but at the points
};

// r(t_i) = y_r(t_i): the targets, enforced on any reference (eq. 6).
template <class Scalar, class Ref>
void pin_targets(const Task<Scalar>& task, Ref& r) {
  for (Index i = 0; i < task.s; ++i) r[task.times[i]] = task.values[i];
}

// Writes r(0..T) for r of length T+1 = task.T+1, for a task whose check() is ok. Every shape moves
// with y0: a constant offset of the measurement (absolute units) offsets the reference alike.
template <class Scalar, class Ref>
void initial_reference(InitialReference mode, const Task<Scalar>& task, Ref& r, Scalar start = Scalar(0)) {
  const Index T = task.T;
  const int* times = task.times;
  const Scalar* values = task.values;
  Index t0 = 0;
  Scalar y0 = start;
  Index t = 0;
  r[0] = start;
  for (Index i = 0; i < task.s; ++i) {
    const Index t1 = times[i];
    const Scalar y1 = values[i];
    for (t = t0 + 1; t <= t1; ++t) {
      const Scalar x = Scalar(t - t0) / Scalar(t1 - t0);
      const Scalar w =
          mode == InitialReference::linear ? x : Scalar(0.5) - Scalar(0.5) * std::cos(Scalar(EIGEN_PI) * x);
      r[t] = mode == InitialReference::zero ? start : y0 + w * (y1 - y0);
    }
    t0 = t1;
    y0 = y1;
  }
  for (t = t0 + 1; t <= T; ++t) r[t] = mode == InitialReference::zero ? start : y0;
  pin_targets(task, r);
}

}  // namespace ipilc
