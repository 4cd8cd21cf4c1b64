// The initial reference r(.,1) through (0, y0) and the critical points (conventions §3), where y0 is
// y(0, 0), the first output of iteration 0: 0 from rest, the recorded one for an initial batch.
#pragma once

#include <cmath>
#include <type_traits>

#include "ipilc/task.hpp"

namespace ipilc {

enum class InitialReference : int {
  smooth,  // half-cosine blend between consecutive points (zero slope at each), held after t_s
  linear,  // piecewise linear through (0, y0) and the points, held after t_s
  zero,    // y0 (zero from rest) but at the points
};

// r(t_i) = y_r(t_i): the targets, enforced on any reference (eq. 6); r is time-major (Batch).
template <class Scalar, class Ref>
void pin_targets(const Task<Scalar>& task, Ref& r) {
  for (Index i = 0; i < task.s; ++i) r[task.times[i] * task.ny + task.output(i)] = task.values[i];
}

// Writes r(0..T) for r of (T+1) ny values (time-major), for a task whose check() is ok: for each
// output, through (0, y0) and that output's points; an output without points holds y0. start: y0
// of each output (ny values), or null for rest. Every shape moves with y0: a constant offset of the
// measurement (absolute units) offsets the reference alike. (start's type is not deduced: nullptr
// is rest.)
template <class Scalar, class Ref>
void initial_reference(InitialReference mode, const Task<Scalar>& task, Ref& r,
                       const std::common_type_t<Scalar>* start) {
  const Index T = task.T, ny = task.ny;
  for (Index j = 0; j < ny; ++j) {
    const Scalar y00 = start ? start[j] : Scalar(0);
    Index t0 = 0;
    Scalar y0 = y00;
    Index t = 0;
    r[j] = y00;
    for (Index i = 0; i < task.s; ++i) {
      if (task.output(i) != j) continue;
      const Index t1 = task.times[i];
      const Scalar y1 = task.values[i];
      for (t = t0 + 1; t <= t1; ++t) {
        const Scalar x = Scalar(t - t0) / Scalar(t1 - t0);
        const Scalar w =
            mode == InitialReference::linear ? x : Scalar(0.5) - Scalar(0.5) * std::cos(Scalar(EIGEN_PI) * x);
        r[t * ny + j] = mode == InitialReference::zero ? y00 : y0 + w * (y1 - y0);
      }
      t0 = t1;
      y0 = y1;
    }
    for (t = t0 + 1; t <= T; ++t) r[t * ny + j] = mode == InitialReference::zero ? y00 : y0;
  }
  pin_targets(task, r);
}

// SISO: start is y0 itself.
template <class Scalar, class Ref>
void initial_reference(InitialReference mode, const Task<Scalar>& task, Ref& r, Scalar start) {
  eigen_assert(task.ny == 1);
  initial_reference(mode, task, r, &start);
}

// From rest (y0 = 0 on every output).
template <class Scalar, class Ref>
void initial_reference(InitialReference mode, const Task<Scalar>& task, Ref& r) {
  initial_reference(mode, task, r, nullptr);
}

}  // namespace ipilc
