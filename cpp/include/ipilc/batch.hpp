// Per-batch memory: previous outputs and inputs, the reference, and the task's critical times.
// The storage belongs to the caller (static arrays on a microcontroller, NumPy or std::vector on a
// host); a Batch only views it, so constructing one allocates nothing.
#pragma once

#include "ipilc/types.hpp"

namespace ipilc {

template <class Scalar>
struct Batch {
  // y: T+1 outputs, u: T inputs, r: T+1 reference values; times: s critical times in 1..T.
  // Before batch k they hold y(.,k-1), u(.,k-1), r(.,k); during it, samples tau <= t hold batch k.
  Batch(Scalar* y_, Scalar* u_, Scalar* r_, Index T_, const int* times_, Index s_)
      : y(y_, T_ + 1), u(u_, T_), r(r_, T_ + 1), times(times_, s_), T(T_) {}

  VectorMap<Scalar> y, u, r;
  Eigen::Map<const Eigen::Matrix<int, Dynamic, 1>> times;
  Index T;

  // Iteration 0 is not run: u(.,0) = 0, y(.,0) = 0 (conventions §1).
  void reset() {
    y.setZero();
    u.setZero();
  }

  Status check() const {
    if (T < 1 || times.size() < 1) return Status::times;
    for (Index i = 0; i < times.size(); ++i) {
      if (times[i] < 1 || times[i] > T) return Status::times;
      if (i > 0 && times[i] <= times[i - 1]) return Status::times;
    }
    return Status::ok;
  }
};

}  // namespace ipilc
