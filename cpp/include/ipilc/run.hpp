// A whole multi-iteration run of a controller against a plant: the host's and firmware_sim's loop.
#pragma once

#include "ipilc/constraints.hpp"
#include "ipilc/controller.hpp"
#include "ipilc/plant.hpp"

namespace ipilc {

// Where a run writes: errors and faults for every iteration; y, u, r (row-major, one row per
// iteration) for the last `keep` iterations only, so that very long batches need not be kept. With
// ny outputs and nu inputs a row holds (T+1) ny outputs and T nu inputs, time-major (Batch).
// The last row of y and u may be the batch memory itself (the run ends with it there).
template <class Scalar>
struct Record {
  Scalar* errors;  // iterations
  Index* faults;   // iterations
  Scalar* y;       // keep x (T+1): y as the controller kept it (the batch memory: measured)
  Scalar* u;       // keep x T
  Scalar* r;       // keep x (T+1): the reference used in that iteration
  Index keep;
  Scalar* y_plant = nullptr;     // keep x (T+1), or null: the plant's own output, before the noise
  Index* diverged_at = nullptr;  // or null: the first iteration 1..K judged diverging or rising, else 0
  Scalar* u_plant = nullptr;     // keep x T, or null: the input the actuator applied (run's actuator)
  Index* relaxed = nullptr;      // iterations, or null: samples whose bounds were relaxed (conventions §10)
  Status* verdicts = nullptr;  // iterations, or null: batch_status() after each batch (ok, diverging, rising, stalled)
  Index* predicted = nullptr;  // iterations, or null: samples whose output limits could not hold (the soft problem)
  Index* measured = nullptr;   // iterations, or null: outputs measured past their limits
};

// The row of a Record that batch k (0-based) of a run of `iterations` writes, or < 0 (not kept). With
// stop, a batch that is not kept writes the last row, so that the last kept row always holds the
// last batch run.
inline Index kept_row(Index k, Index iterations, Index keep, bool stop) {
  const Index late = k - (iterations - keep);
  return late >= 0 || !stop || keep == 0 ? late : keep - 1;
}

// What a run feeds its loop besides the plant; each null (or false) for none. w and noise are
// K x (T+1), row-major, w(t,k) at w[(k-1)(T+1) + t] (ny outputs: K x (T+1) x ny, time-major): disturbance is the
// equation error of eq. (1), through 1/A; noise is added to the measurement only, what a sensor does (the controller
// gets y + noise, the plant runs on). stop: end the run after the first batch the divergence guard judges diverging or
// rising (batch_status); the last kept row then holds that batch (rows of iterations not run are not written).
// actuator: the plant gets the command through it (Actuator::apply), and with its feedback the controller is told what
// was applied (Controller::applied); SISO only (the actuator has one input's limits).
template <class Scalar>
struct RunOptions {
  const Scalar* disturbance = nullptr;
  const Scalar* noise = nullptr;
  const Actuator<Scalar>* actuator = nullptr;
  bool stop = false;
};

// A run's observer: called as before(k, ctl) before batch k (0-based) begins, when ctl holds the
// model that batch uses (Adaptive::model). The default observes nothing.
struct NoObserver {
  template <class Ctl>
  void operator()(Index, const Ctl&) const {}
};

// Whether a plant is SISO (output(w) returns y): CarimaPlant says so, any other plant is.
template <class P, class = void>
struct siso_plant : std::true_type {};
template <class P>
struct siso_plant<P, std::void_t<decltype(P::siso)>> : std::bool_constant<P::siso> {};

// Runs iterations k = 1..K from the batch memory's current contents, as `options` says (above).
// Runs nothing unless ctl is set up.
template <class Ctl, class Plant, class Scalar, class Observer = NoObserver>
Status run(Ctl& ctl, Plant& plant, Index iterations, const Record<Scalar>& out, const RunOptions<Scalar>& options = {},
           Observer before = {}) {
  const Scalar* const w = options.disturbance;
  const Scalar* const noise = options.noise;
  const Actuator<Scalar>* const actuator = options.actuator;
  const bool stop = options.stop;
  if (ctl.status() != Status::ok) return ctl.status();
  if (actuator && actuator->check() != Status::ok) return actuator->check();
  constexpr bool siso = siso_plant<Plant>::value;
  if (actuator && !siso) return Status::channels;
  const Batch<Scalar>& b = ctl.batch();
  const Index T = b.T, p = b.ny, q = b.nu;
  if constexpr (!siso)
    if (plant.outputs() != p || plant.inputs() != q) return Status::channels;
  if (out.diverged_at) *out.diverged_at = 0;
  for (Index k = 0; k < iterations; ++k) {
    const Index row = kept_row(k, iterations, out.keep, stop);
    if (row >= 0) VectorMap<Scalar>(out.r + row * (T + 1) * p, (T + 1) * p) = b.r;
    const Scalar* wk = w ? w + k * (T + 1) * p : nullptr;
    const Scalar* nk = noise ? noise + k * (T + 1) * p : nullptr;
    Scalar* yp = row >= 0 && out.y_plant ? out.y_plant + row * (T + 1) * p : nullptr;
    Scalar* up = row >= 0 && out.u_plant ? out.u_plant + row * T * q : nullptr;
    before(k, static_cast<const Ctl&>(ctl));
    ctl.begin_batch();
    plant.reset();
    if constexpr (!siso) {  // ny outputs, nu inputs: the samples through small buffers
      typename Plant::Sz::VecY y(p), measured(p);
      typename Plant::Sz::VecU u(q);
      for (Index t = 0; t <= T; ++t) {
        plant.output(wk ? wk + t * p : nullptr, y.data());
        for (Index j = 0; yp && j < p; ++j) yp[t * p + j] = y[j];  // (a loop: GCC 12 warns of Eigen's packet path here)
        measured = y;
        if (nk) measured += Eigen::Map<const Vector<Scalar>>(nk + t * p, p);
        if (t == T) {
          out.errors[k] = ctl.end_batch(measured.data());
          break;
        }
        ctl.step(measured.data(), u.data());
        plant.input(u.data());
      }
    } else if (!nk && !yp && !actuator) {  // the plain loop, kept free of the branches below (it is the hot one)
      for (Index t = 0; t < T; ++t) plant.input(ctl.step(plant.output(wk ? wk[t] : Scalar(0))));
      out.errors[k] = ctl.end_batch(plant.output(wk ? wk[T] : Scalar(0)));
    } else {
      Scalar last = 0;  // the actuator's previous input: at rest before t = 0
      for (Index t = 0; t <= T; ++t) {
        const Scalar y = plant.output(wk ? wk[t] : Scalar(0));  // the plant's own output
        if (yp) yp[t] = y;
        const Scalar measured = nk ? y + nk[t] : y;  // what the sensor reports
        if (t == T) {
          out.errors[k] = ctl.end_batch(measured);
          break;
        }
        Scalar u = ctl.step(measured);
        if (actuator) {
          u = last = actuator->apply(u, last);
          if (actuator->feedback) ctl.applied(u);
        }
        if (up) up[t] = u;
        plant.input(u);
      }
    }
    out.faults[k] = ctl.faults();
    if (out.relaxed) out.relaxed[k] = ctl.relaxed();
    if (out.predicted) out.predicted[k] = ctl.predicted();
    if (out.measured) out.measured[k] = ctl.measured();
    if (row >= 0) {
      VectorMap<Scalar>(out.y + row * (T + 1) * p, (T + 1) * p) = b.y;
      VectorMap<Scalar>(out.u + row * T * q, T * q) = b.u;
    }
    const Status verdict = ctl.batch_status();
    if (out.verdicts) out.verdicts[k] = verdict;
    if (verdict == Status::diverging || verdict == Status::rising) {
      if (out.diverged_at && *out.diverged_at == 0) *out.diverged_at = k + 1;
      if (stop) break;
    }
  }
  return Status::ok;
}

// One row of the batch-to-batch map of the error (docs/tuning.md, conventions §9): without noise,
// disturbance or faults, and from rest, a batch is linear in e_k = r(.,k) - y(.,k-1) over t = 1..T,
// and so is e_{k+1} = r(.,k+1) - y(.,k) = W e_k. The batch is run with the memory holding u(.,k-1) =
// y(.,k-1) = 0 and r(.,k) = [0, e_k] (the critical entries of r are e_k's, as the targets would be),
// and e_{k+1} is written to next (T values). So W comes from the step itself, never from the lifted
// plant (which overflows on unstable plants). The batch's inputs are the increments v_k = u(.,k) -
// u(.,k-1) = U e_k, the input map, written to input (T values) unless it is null. With ny outputs and
// nu inputs (a plant that is not SISO), e and next hold T ny values and input T nu, time-major as the
// batch (e(t)_j at (t-1) ny + j for t = 1..T). ctl: set up (it overwrites its batch memory). Returns
// the batch's faults (a row with faults is not linear), or -1 when ctl is not set up.
template <class Ctl, class Plant, class Scalar>
Index map_batch(Ctl& ctl, Plant& plant, const Scalar* e, Scalar* next, Scalar* input = nullptr) {
  if (ctl.status() != Status::ok) return -1;
  Batch<Scalar> b = ctl.batch();  // a view of the controller's memory
  const Index T = b.T, p = b.ny, q = b.nu;
  b.y.setZero();
  b.u.setZero();
  b.r.head(p).setZero();
  b.r.tail(T * p) = Eigen::Map<const Vector<Scalar>>(e, T * p);
  ctl.begin_batch();
  plant.reset();
  if constexpr (siso_plant<Plant>::value) {
    for (Index t = 0; t < T; ++t) plant.input(ctl.step(plant.output(Scalar(0))));
    ctl.end_batch(plant.output(Scalar(0)));
  } else {
    typename Plant::Sz::VecY y(p);
    typename Plant::Sz::VecU u(q);
    for (Index t = 0; t < T; ++t) {
      plant.output(nullptr, y.data());
      ctl.step(y.data(), u.data());
      plant.input(u.data());
    }
    plant.output(nullptr, y.data());
    ctl.end_batch(y.data());
  }
  Eigen::Map<Vector<Scalar>>(next, T * p) = b.r.tail(T * p) - b.y.tail(T * p);
  if (input) Eigen::Map<Vector<Scalar>>(input, T * q) = b.u;
  return ctl.faults();
}

}  // namespace ipilc
