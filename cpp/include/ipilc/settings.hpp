// The controller's options (constant description beside the model and the tuning): one value with
// named defaults, checked once by setup.
#pragma once

#include <limits>

#include "ipilc/types.hpp"

namespace ipilc {

// The reference of eqs. (7)-(8): updated after every batch (UR), or kept as r(.,1) (FR).
enum class ReferenceMode : int { updating, fixed };

// Where the first batch starts from: rest (iteration 0 is u = y = 0, conventions §1; setup writes
// the zeros), or the batch memory as the caller filled it (a recorded or restored batch; checked).
enum class Start : int { rest, memory };

// Everything setup takes besides the model, the tuning, the task, the batch memory and the limits.
// A default-constructed Settings is the paper's: updating reference with lambda0 = -0.8, from rest,
// the divergence guard at 1e3 (Defaults).
template <class Scalar>
struct Settings {
  ReferenceMode reference = ReferenceMode::updating;
  Scalar lambda0 = Scalar(Defaults::lambda0);  // the rate of eq. (8), in (-2, 0); unused by the fixed reference
  Start start = Start::rest;
  // The divergence guard (Controller::batch_status): a batch whose E_p exceeds this factor times
  // the run's level is diverging; > 1, inf: only an overflowing input is.
  Scalar divergence = Scalar(Defaults::divergence);
  // The supervisor (Controller::batch_status): its window in batches (0: off), the tolerance on
  // E_p relative to sum y_r^2 below which a run is converged, and the growth over the best E_p.
  Index window = Defaults::window;
  Scalar tolerance = Scalar(Defaults::tolerance);
  Scalar growth = Scalar(Defaults::growth);
  // One rate of eq. (8) per output (ny values, viewed), or null: lambda0 for every output.
  const Scalar* lambda0s = nullptr;

  // The rules: lambda0 in (-2, 0) for the updating reference (eqs. 7-8: the reference moves toward
  // the output only there), then the guard's factor > 1, then the supervisor's.
  Status check(Index ny = 1) const {
    if (reference == ReferenceMode::updating) {
      if (!lambda0s && !in_rate(lambda0)) return Status::lambda0;
      for (Index j = 0; lambda0s && j < ny; ++j)
        if (!in_rate(lambda0s[j])) return Status::lambda0;
    }
    if (!(divergence > Scalar(1))) return Status::divergence;
    if (window < 0 || !(tolerance >= Scalar(0) && tolerance < std::numeric_limits<Scalar>::infinity()) ||
        !(growth > Scalar(1)))
      return Status::supervision;
    return Status::ok;
  }

  // The rate of output j (eq. 8).
  Scalar rate(Index j) const { return lambda0s ? lambda0s[j] : lambda0; }

 private:
  static bool in_rate(Scalar l) { return l > Scalar(-2) && l < Scalar(0); }
};

}  // namespace ipilc
