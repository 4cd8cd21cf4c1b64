// Per-batch memory: previous outputs and inputs, and the reference. The storage belongs to the
// caller (static arrays on a microcontroller, NumPy or std::vector on a host); a Batch only views
// it, so constructing one allocates nothing. It is sized from, and checked against, a Task.
#pragma once

#include "ipilc/task.hpp"

namespace ipilc {

template <class Scalar>
struct Batch {
  // y: T+1 outputs, u: T inputs, r: T+1 reference values; with ny outputs and nu inputs, each
  // sample holds ny (y, r) or nu (u) values, time-major: y(t) is y[t ny .. t ny + ny - 1].
  // Before batch k they hold y(.,k-1), u(.,k-1), r(.,k); during it, samples tau <= t hold batch k.
  // Between batches the caller may overwrite u with the input the actuator really applied.
  // These three are the whole learned state: kept (in retained RAM, flash, a file), they restart
  // the controller where it was (setup with Start::memory).
  // undo (optional, undo_size() values): where the step saves each sample of y, r and u before it
  // overwrites it, so that Controller::abort_batch() can put batch k-1 back; nullptr: no abort.
  Batch(Scalar* y_, Scalar* u_, Scalar* r_, Index T_, Scalar* undo_ = nullptr) : Batch(y_, u_, r_, T_, {}, undo_) {}
  Batch(Scalar* y_, Scalar* u_, Scalar* r_, Index T_, Channels c, Scalar* undo_ = nullptr)
      : y(y_, (T_ + 1) * c.ny), u(u_, T_ * c.nu), r(r_, (T_ + 1) * c.ny), T(T_), ny(c.ny), nu(c.nu), undo(undo_) {}

  VectorMap<Scalar> y, u, r;
  Index T, ny, nu;
  Scalar* undo;  // [y(0..T), r(0..T), u(0..T-1)] as before the batch, for the samples it has reached

  // The values the undo storage holds: 2 (T+1) ny + T nu (3T+2 for SISO).
  Index undo_size() const { return 2 * (T + 1) * ny + T * nu; }

  // Iteration 0 is not run: u(.,0) = 0, y(.,0) = 0 (conventions §1).
  void reset() {
    y.setZero();
    u.setZero();
  }

  // Sized for the task, with a reference that is finite and small enough that E_p cannot overflow.
  Status check(const Task<Scalar>& task) const {
    if (T != task.T || y.data() == nullptr || u.data() == nullptr || r.data() == nullptr || nu < 1)
      return Status::batch_size;
    if (ny != task.ny) return Status::channels;
    return check_range(Status::reference, r.data(), r.size(), task.s);
  }

  // The previous batch y(.,k-1), u(.,k-1) held here (a recorded or restored batch): every value
  // finite and within signal_limit(s), inputs as outputs (an input beyond it drives the plant's
  // outputs past it: every E_p after it would be a lost measurement).
  Status check_memory(const Task<Scalar>& task) const {
    const bool ok = in_range(y.data(), y.size(), task.s) && in_range(u.data(), u.size(), task.s);
    return ok ? Status::ok : Status::memory;
  }
};

}  // namespace ipilc
