// The IPILC step (eqs. 9-23) with the updating reference (eqs. 7-8), one sample at a time.
#pragma once

#include <cmath>
#include <limits>
#include <optional>
#include <utility>

#include "ipilc/batch.hpp"
#include "ipilc/constraints.hpp"
#include "ipilc/gains.hpp"
#include "ipilc/detail/qp.hpp"
#include "ipilc/reference.hpp"
#include "ipilc/settings.hpp"

namespace ipilc {

// Set up once: setup(model, tuning, task, batch, settings, constraints) checks everything and
// computes the gains; only then does the controller act. Per batch: begin_batch(); u(t) = step(y(t)) for
// t = 0..T-1; E_p = end_batch(y(T)), then batch_status() says whether the run diverges; or, at any
// point of an open batch, abort_batch(). The step reads and overwrites the batch memory in place and
// allocates nothing. After a step the caller may report the input the actuator really applied
// (applied(u), or by writing batch.u[t]): the controller then learns from it (anti-windup).
// Bounded: room for actuator limits (setup's constraints, conventions §10): each step then solves
// the QP of its sample (detail/qp.hpp) whenever the unconstrained step would break a bound.
template <class Scalar, int n = Dynamic, int m = Dynamic, int N = Dynamic, int M = Dynamic, bool Bounded = false>
class Controller {
 public:
  using Sz = Sizes<Scalar, n, m, N, M>;
  using GainsT = Gains<Scalar, n, m, N, M, Bounded>;

  // The one setup: the model and tuning (Gains::check), the task (Task::check), the batch memory
  // against the task (Batch::check, and Batch::check_memory when settings.start is Start::memory),
  // and the settings (Settings::check). Computes the gains up to min(N, T), pins the targets in r
  // (eq. 6), and from rest zeros y and u (iteration 0). Anything but Status::ok leaves the
  // controller not ready, viewing no memory: step() then returns 0 and end_batch() NaN.
  // constraints (viewed, not copied: its values must outlive the controller): the actuator limits
  // (Constraints::check against T; Status::unbounded unless Bounded); null or none given: the
  // unconstrained step.
  Status setup(const Carima<Scalar, n, m>& model, const Tuning<Scalar, N, M>& tuning, const Task<Scalar>& task,
               const Batch<Scalar>& batch, const Settings<Scalar>& settings = {},
               const Constraints<Scalar>* constraints = nullptr) {
    status_ = setup_(model, tuning, task, batch, settings, constraints);
    return status_;
  }

  Status status() const { return status_; }

  void begin_batch() {
    t_ = 0;
    next_critical_ = 0;
    ep_ = 0;
    faults_ = overflows_ = relaxed_ = 0;
    u_last_ = up_last_ = 0;
    verdict_ = Status::ok;
    dy_.setZero();
    v_.setZero();
    if constexpr (Bounded) hint_.t = -1;
  }

  // y = y(t,k) measured; returns u(t,k). Past t = T-1 it returns 0 and changes nothing.
  Scalar step(Scalar y) {
    if (!batch_) return Scalar(0);  // never set up: there is no memory to read
    const Index t = t_;
    if (t >= batch_->T) return Scalar(0);
    if (undo_) {  // sample t of y(.,k-1), r(.,k), u(.,k-1), before measure() and eq. (9) overwrite it
      const Index T = batch_->T;
      undo_[t] = batch_->y[t];
      undo_[T + 1 + t] = batch_->r[t];
      undo_[2 * (T + 1) + t] = batch_->u[t];
    }
    if (t > 0 && batch_->u[t - 1] != u_last_ && take_applied(t - 1) && v_.size() > 0)  // an applied input:
      v_[0] = batch_->u[t - 1] - up_last_;                                             // the free response remembers it
    const bool measured = measure(t, y);
    const Index NN = gains_.k.rows();
    const Index h = NN < batch_->T - t ? NN : batch_->T - t;  // N_t = min(N, T - t)
    Scalar v = 0;
    if (measured) {
      // eq. (23): v(t,k) = first row of K_t . (r(t+1..t+N_t, k) - F(t,k) - H(t,k)), F folded in,
      // and the learning gain too (setup scales the gains by gamma); the applied increment is
      // what the free response of eq. (19) remembers.
      v = gains_.k.col(h - 1).head(h).dot(batch_->r.segment(t + 1, h) - batch_->y.segment(t + 1, h)) -
          gains_.cy.col(h - 1).dot(dy_) - gains_.cv.col(h - 1).dot(v_);
    }
    const Scalar up = batch_->u[t];  // u(t,k-1)
    Scalar u = up + v;               // eq. (9)
    const bool finite = std::isfinite(u);
    if (!finite) {  // overflow: fall back to the previous batch's input
      if (measured) {
        ++faults_;
        ++overflows_;
      }
      v = 0;
      u = up;
    }
    if constexpr (Bounded) {
      // The common case first: the whole horizon at fixed sizes, V* inside every bound (else
      // inside_fixed leaves V* in x_ for the QP: formed).
      bool inside = false, formed = false;
      if constexpr (n != Dynamic && Sz::mv != Dynamic && N != Dynamic && M != Dynamic)
        if (bounded_ && measured && finite && h == N) {
          inside = limits_.scalar() ? inside_fixed<true>(t, v) : inside_fixed<false>(t, v);
          formed = true;
        }
      if (bounded_ && !inside) u = bound(t, h, measured && finite, formed, v);
    }
    batch_->u[t] = u;
    push_front(v_, v);
    u_last_ = u;
    up_last_ = up;
    t_ = t + 1;
    return u;
  }

  // The input the actuator really applied at the last step of this batch (saturated, rate-limited,
  // or set by hand): written into the batch memory, u(t,k), which is what the next steps (the free
  // response of eq. 19 and the rate bound) and the next batch learn from. The same as writing
  // batch.u[t] between step() calls. Status::applied before the batch's first step, or for a
  // non-finite u; nothing changes then. A non-finite value written into batch.u directly is no
  // input either: the next step (or end_batch) puts the command back and counts a fault.
  Status applied(Scalar u) {
    if (!batch_) return Status::not_ready;
    if (t_ == 0 || !std::isfinite(u)) return Status::applied;
    batch_->u[(t_ > batch_->T ? batch_->T : t_) - 1] = u;
    return Status::ok;
  }

  // y = y(T,k), the last output of the batch; returns E_p(k) of eq. (25), NaN when a critical
  // output could not be measured, or when called before all T steps.
  Scalar end_batch(Scalar y) {
    if (!batch_ || t_ != batch_->T) return std::numeric_limits<Scalar>::quiet_NaN();
    if (batch_->u[t_ - 1] != u_last_) take_applied(t_ - 1);  // the next batch learns from it
    measure(batch_->T, y);
    t_ = batch_->T + 1;
    judge();
    return ep_;
  }

  // The divergence guard's verdict on the last ended batch: Status::diverging when an input of it
  // overflowed, or, from the second batch since setup on, its E_p exceeds Settings::divergence times the run's
  // level: the larger of sum y_r(t_i)^2 (the E_p of no output at all) and the first E_p since
  // setup. Not the best E_p so far: after convergence, noise or a disturbance lifts E_p by any
  // factor above a best near zero. The first batch has nothing to grow from (a large first E_p is
  // a large disturbance or a bad start as often as an unstable loop). Else ok. A NaN E_p (a lost
  // critical measurement) is a fault, not divergence. Two comparisons per batch; the run goes on
  // unless the caller stops it.
  Status batch_status() const { return verdict_; }
  Scalar level() const { return level_; }  // the guard's level: sum y_r^2, or the first E_p if larger

  // Undoes the open batch: y(.,k-1), u(.,k-1), r(.,k) back as they were before begin_batch(), bit
  // for bit, then begins it again, so that the next batch is as if this one never ran. Costs the
  // batch's undo storage (3T+2 values, Batch::undo; Status::no_undo without it) and at most 3T+2
  // copies. Between batches (after end_batch) there is nothing to undo: ok, nothing changes.
  Status abort_batch() {
    if (!batch_) return Status::not_ready;
    Scalar* undo = undo_;
    if (!undo) return Status::no_undo;
    const Index T = batch_->T;
    if (t_ > T) return Status::ok;
    for (Index t = 0; t < t_; ++t) {  // samples 0..t_-1 were measured (y, r) and stepped (u)
      batch_->y[t] = undo[t];
      batch_->r[t] = undo[T + 1 + t];
      batch_->u[t] = undo[2 * (T + 1) + t];
    }
    begin_batch();
    return Status::ok;
  }

  // Between batches: the gains for another model of the same orders (an adaptive estimate,
  // adaptive.hpp), computed as setup computes them into the caller's `scratch`, then swapped in.
  // Anything but ok leaves the gains as they were. Fixed sizes: no heap; dynamic sizes allocate
  // scratch the first time.
  Status update_model(const Carima<Scalar, n, m>& model, const Tuning<Scalar, N, M>& tuning, GainsT& scratch) {
    if (!batch_) return Status::not_ready;
    if (model.order_a() != dy_.size() || model.order_b() != v_.size() + 1) return Status::bad_size;
    const Status s = make_gains(scratch, model, tuning, batch_->T, bounded_);
    if (s == Status::ok) std::swap(gains_, scratch);
    return s;
  }

  Index faults() const { return faults_; }    // samples of this batch whose fallback was used
  Index relaxed() const { return relaxed_; }  // samples of this batch whose bounds were relaxed (§10)
  Index time() const { return t_; }
  const Batch<Scalar>& batch() const {  // once setup() returned ok
    eigen_assert(batch_.has_value());
    return *batch_;
  }

 private:
  Status setup_(const Carima<Scalar, n, m>& model, const Tuning<Scalar, N, M>& tuning, const Task<Scalar>& task,
                const Batch<Scalar>& batch, const Settings<Scalar>& settings, const Constraints<Scalar>* constraints) {
    batch_.reset();
    undo_ = nullptr;
    bounded_ = constraints && constraints->any();
    if (bounded_ && !Bounded) return Status::unbounded;
    const Status ds = GainsT::check(model, tuning);
    if (ds != Status::ok) return ds;
    const Status ts = task.check();
    if (ts != Status::ok) return ts;
    const Status bs = batch.check(task);
    if (bs != Status::ok) return bs;
    const Status ms = settings.start == Start::memory ? batch.check_memory(task) : Status::ok;
    if (ms != Status::ok) return ms;
    const Status ss = settings.check();
    if (ss != Status::ok) return ss;
    const Status cs = bounded_ ? constraints->check(task.T) : Status::ok;
    if (cs != Status::ok) return cs;
    const Status gs = make_gains(gains_, model, tuning, task.T, bounded_);  // eqs. (18)-(22), once
    if (gs != Status::ok) return gs;
    if constexpr (Bounded) {
      if (bounded_) {
        limits_ = Limits<Scalar>(*constraints);
        qp_.reserve(tuning.S.rows());
        hint_.reserve(tuning.S.rows());
        x_.setZero(tuning.S.rows());
      }
    }
    task_ = task;
    limit_ = signal_limit<Scalar>(task.s);
    batch_.emplace(batch);
    undo_ = batch.undo;
    if (settings.start == Start::rest) batch_->reset();
    pin_targets(task_, batch_->r);
    lambda0_ =
        settings.reference == ReferenceMode::updating ? settings.lambda0 : Scalar(0);  // fixed: lambda = 0 in eq. (7)
    factor_ = settings.divergence;
    dy_.setZero(model.order_a());
    v_.setZero(model.order_b() - 1);
    judged_ = false;
    level_ = 0;
    for (Index i = 0; i < task.s; ++i) level_ += task.values[i] * task.values[i];  // <= max / 8: checked
    begin_batch();
    return Status::ok;
  }

  // The input the caller wrote at sample t, the last stepped one, over the command u_last_: kept if
  // finite; else the command is put back and the sample counts as a fault (false).
  bool take_applied(Index t) {
    if (std::isfinite(batch_->u[t])) return true;
    batch_->u[t] = u_last_;
    ++faults_;
    return false;
  }

  // The divergence guard (batch_status): after each batch, against the level (see batch_status).
  void judge() {
    if (overflows_ > 0) {
      verdict_ = Status::diverging;
      return;
    }
    if (!(ep_ == ep_)) return;                   // NaN: a lost critical measurement, counted as a fault
    if (!judged_ && ep_ > level_) level_ = ep_;  // the first finite E_p since setup
    if (judged_ && level_ > 0 && ep_ > factor_ * level_) verdict_ = Status::diverging;
    judged_ = true;
  }

  // The gains of the step for h = 1..min(N, T): eqs. (18)-(22), and the learning gain folded in
  // (u = u(t,k-1) + gamma v: eq. 23 is linear, so its gains are scaled).
  static Status make_gains(GainsT& gains, const Carima<Scalar, n, m>& model, const Tuning<Scalar, N, M>& tuning,
                           Index T, bool full) {
    const Status gs = gains.compute(model, tuning, T, full);
    if (gs != Status::ok || tuning.gamma == Scalar(1)) return gs;
    gains.k *= tuning.gamma;
    gains.cy *= tuning.gamma;
    gains.cv *= tuning.gamma;
    if constexpr (Bounded) {  // the QP's target is gamma V*: the moves the unconstrained law would apply
      gains.full.k *= tuning.gamma;
      gains.full.cy *= tuning.gamma;
      gains.full.cv *= tuning.gamma;
    }
    return Status::ok;
  }

  // V* of the full horizon (N_t = N, M_t = M) breaks no bound: the test of SampleQp::inside with
  // every size known at compile time (V* in a local vector, copied into x_ for bound() when the
  // test fails). Scalars: every bound one value (Limits::scalar), decided by the step, so that each
  // copy holds only its own registers. (A member
  // template, as bound(): compiled only where it is called, Bounded and fixed sizes.)
  template <bool Scalars>
  EIGEN_DONT_INLINE bool inside_fixed(Index t, Scalar v) {
    const Scalar u_last = t > 0 ? batch_->u[t - 1] : Scalar(0);
    constexpr Index at = (N - 1) * M;
    const Eigen::Matrix<Scalar, N, 1> e = batch_->r.template segment<N>(t + 1) - batch_->y.template segment<N>(t + 1);
    Eigen::Matrix<Scalar, M, 1> x;  // local: no store the bounds' loads must wait for
    x[0] = v;
    for (Index j = 1; j < M; ++j) {
      Scalar xj = gains_.full.k.template block<N, 1>(0, at + j).dot(e) -
                  gains_.full.cy.template block<n, 1>(0, at + j).dot(dy_);
      if constexpr (Sz::mv != 0) xj -= gains_.full.cv.template block<Sz::mv, 1>(0, at + j).dot(v_);
      x[j] = xj;
    }
    if (SampleQp<Scalar, M>::template inside_strided<Scalars>(limits_, t, M, batch_->u.data() + t, u_last, x))
      return true;
    for (Index j = 0; j < M; ++j) x_[j] = x[j];  // (not x_ = x: GCC's -Warray-bounds misreads the packet copy)
    return false;
  }

  // The constrained step (conventions §10), after the unconstrained one: solve (a measured sample
  // whose u did not overflow): the QP from V* (its first move is v; formed: inside_fixed left V* in
  // x_ and found that it breaks a bound); else the fallback, u(t,k-1) moved into the bounds of
  // sample t. Returns u(t,k) inside the kept bounds and makes v the applied increment; when V*
  // breaks no bound, u = u(t,k-1) + v and v as it came: bit for bit.
  // A member template: compiled for Bounded controllers only (an explicit instantiation of the class
  // does not instantiate it).
  template <bool B = Bounded>
  EIGEN_DONT_INLINE Scalar bound(Index t, Index h, bool solve, bool formed, Scalar& v) {
    const Scalar up = batch_->u[t];
    const Scalar u_last = t > 0 ? batch_->u[t - 1] : Scalar(0);  // u(t-1,k), as applied
    bool relaxed = false;
    if (solve) {
      const Index MM = gains_.full.M_, Mt = h < MM ? h : MM, at = (h - 1) * MM;
      if (!formed) {
        const auto e = batch_->r.segment(t + 1, h) - batch_->y.segment(t + 1, h);  // r - H, eq. (20)
        x_[0] = v;
        for (Index j = 1; j < Mt; ++j) {  // V*_j: row j of K_t, eq. (22), with F folded in
          Scalar x = gains_.full.k.col(at + j).head(h).dot(e) - gains_.full.cy.col(at + j).dot(dy_);
          if constexpr (Sz::mv != 0) x -= gains_.full.cv.col(at + j).dot(v_);
          x_[j] = x;
        }
      }
      if (x_.head(Mt).allFinite()) {
        const auto J = gains_.full.J.block(at, 0, Mt, Mt);
        const Scalar* up_t = batch_->u.data() + t;
        const QpOutcome o = formed ? qp_.solve_outside(limits_, t, Mt, up_t, u_last, J, x_, hint_)
                                   : qp_.solve(limits_, t, Mt, up_t, u_last, J, x_, hint_);
        if (o.untouched) return up + v;  // V* breaks no bound (SampleQp::inside): bit for bit
        relaxed = o.kept != Kept::all;
        if (o.solved && std::isfinite(x_[0])) {
          const Scalar u = qp_.clamp(up + x_[0]);
          if (u != up + v) v = u - up;
          relaxed_ += relaxed;
          return u;
        }
      } else {
        ++overflows_;  // a later move overflowed: as an overflow of the step's own
      }
      ++faults_;  // the QP did not finish (or overflowed): the fallback
    }
    relaxed = qp_.fallback(limits_, t, up, u_last) != Kept::all || relaxed;
    relaxed_ += relaxed;
    const Scalar u = qp_.clamp(up);
    v = u - up;
    return u;
  }

  // Records y(t,k): dy(t) for the free response, E_p at a critical time, and eq. (7) in place,
  // since r(t,k) is not needed again in batch k. A y that is not finite, or beyond signal_limit (E_p
  // could overflow), is a lost measurement: y(t,k-1) is kept (dy = 0), and it is counted.
  bool measure(Index t, Scalar y) {
    const bool critical = next_critical_ < task_.s && task_.times[next_critical_] == t;
    if (critical) ++next_critical_;
    if (!(std::abs(y) <= limit_)) {  // NaN compares false
      ++faults_;
      push_front(dy_, Scalar(0));
      if (critical) ep_ = std::numeric_limits<Scalar>::quiet_NaN();
      return false;
    }
    push_front(dy_, y - batch_->y[t]);
    batch_->y[t] = y;
    if (critical) {
      const Scalar e = task_.values[next_critical_ - 1] - y;  // y_r(t_i) - y(t_i,k), eq. (25)
      ep_ += e * e;
    } else if (t >= 1) {
      batch_->r[t] += lambda0_ * (batch_->r[t] - y);  // eq. (7), lambda(t) = lambda0 off the points (8)
    }
    return true;
  }

  GainsT gains_;
  Task<Scalar> task_{};
  std::optional<Batch<Scalar>> batch_;  // a view: set by setup(), no heap
  Scalar lambda0_ = 0;
  Scalar* undo_ = nullptr;  // Batch::undo, or null
  Scalar limit_ = 0;        // signal_limit(s)
  Status status_ = Status::not_ready;
  typename Sz::VecA dy_;                                          // dy(t), .., dy(t-n+1)
  typename Sz::VecPastV v_;                                       // v(t-1), .., v(t-m+1)
  Index t_ = 0, next_critical_ = 0, faults_ = 0, overflows_ = 0;  // overflows_: of the step's u
  Index relaxed_ = 0;
  Scalar u_last_ = 0, up_last_ = 0;  // the last step's u(t,k) and u(t,k-1): an applied input differs
  bool bounded_ = false;             // constraints given (Bounded only)
  struct NoQp {};
  std::conditional_t<Bounded, Limits<Scalar>, NoQp> limits_{};  // views the caller's Constraints values
  std::conditional_t<Bounded, SampleQp<Scalar, M>, NoQp> qp_{};
  std::conditional_t<Bounded, typename Sz::ScratchM, NoQp> x_{};                  // V* in, V out
  std::conditional_t<Bounded, typename SampleQp<Scalar, M>::Hint, NoQp> hint_{};  // per batch: the warm start
  Scalar ep_ = 0;
  // The divergence guard: its factor (Settings::divergence), the level (sum y_r^2, or the first E_p if larger), whether
  // a finite E_p has set it, the verdict.
  Scalar factor_ = Scalar(Defaults::divergence), level_ = 0;
  bool judged_ = false;
  Status verdict_ = Status::ok;
};

}  // namespace ipilc
