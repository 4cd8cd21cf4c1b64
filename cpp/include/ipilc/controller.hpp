// The IPILC step (eqs. 9-23) with the updating reference (eqs. 7-8), one sample at a time.
#pragma once

#include <cmath>
#include <limits>
#include <optional>
#include <utility>

#include "ipilc/batch.hpp"
#include "ipilc/constraints.hpp"
#include "ipilc/gains.hpp"
#include "ipilc/limiter.hpp"
#include "ipilc/reference.hpp"
#include "ipilc/settings.hpp"

namespace ipilc {

// Set up once: setup(model, tuning, task, batch, settings, constraints) checks everything and
// computes the gains; only then does the controller act. Per batch: begin_batch(); u(t) = step(y(t)) for
// t = 0..T-1; E_p = end_batch(y(T)), then batch_status() says whether the run diverges; or, at any
// point of an open batch, abort_batch(). The step reads and overwrites the batch memory in place and
// allocates nothing. After a step the caller may report the input the actuator really applied
// (applied(u), or by writing batch.u[t]): the controller then learns from it (anti-windup).
// Limiter: the policy for actuator limits (limiter.hpp): NoLimiter, or QpLimiter, with which each
// step solves the QP of its sample (conventions §10) whenever the unconstrained step would break a
// bound of setup's constraints.
// ny, nu: outputs and inputs (docs/mimo.md); the default 1, 1 is the SISO controller of the paper,
// whose step(y) returns u. With more, step(y, u) reads ny measurements and writes nu inputs, and
// the batch memory, the task and the tuning are the multivariable ones (time-major).
template <class Scalar, int n = Dynamic, int m = Dynamic, int N = Dynamic, int M = Dynamic,
          template <class, int, int, int, int, int, int> class Limiter = NoLimiter, int ny = 1, int nu = 1>
class Controller {
 public:
  using Sz = Sizes<Scalar, n, m, N, M, ny, nu>;
  using LimiterT = Limiter<Scalar, n, m, N, M, ny, nu>;
  using StateT = StepState<Scalar, n, m, N, M, LimiterT::full_gains, ny, nu>;
  using GainsT = typename StateT::GainsT;
  using Model = Carima<Scalar, n, m, ny, nu>;
  using TuningT = Tuning<Scalar, N, M, ny, nu>;
  static constexpr bool siso = ny == 1 && nu == 1;

  // The one setup: the model and tuning (Gains::check), the task (Task::check), the batch memory
  // against the task (Batch::check, and Batch::check_memory when settings.start is Start::memory),
  // and the settings (Settings::check). Computes the gains up to min(N, T), pins the targets in r
  // (eq. 6), and from rest zeros y and u (iteration 0). Anything but Status::ok leaves the
  // controller not ready, viewing no memory: step() then returns 0 and end_batch() NaN.
  // constraints (viewed, not copied: its values must outlive the controller): the actuator limits
  // (Constraints::check against T; Status::unbounded with NoLimiter); null or none given: the
  // unconstrained step.
  Status setup(const Model& model, const TuningT& tuning, const Task<Scalar>& task, const Batch<Scalar>& batch,
               const Settings<Scalar>& settings = {}, const Constraints<Scalar>* constraints = nullptr) {
    status_ = setup_(model, tuning, task, batch, settings, constraints);
    return status_;
  }

  Status status() const { return status_; }

  // The order of the calls: begin_batch(); step() T times (applied() after any of them); end_batch();
  // abort_batch() at any point. What `call` would meet now: Status::ok, or the rule it breaks
  // (batch_open, no_batch, batch_over, batch_incomplete; Status::applied before the batch's first
  // step; not_ready). The calls themselves do not ask it: out of order they stay safe (step()
  // returns 0 past T, end_batch() NaN before T, begin_batch() starts the batch again), and a loop
  // that keeps the order pays nothing for it. A host that wants errors asks first (ipilc.Online).
  Status expect(Call call) const {
    if (!s_.batch) return Status::not_ready;
    const bool open = this->open();
    switch (call) {
      case Call::begin:
      case Call::between:
        return open ? Status::batch_open : Status::ok;
      case Call::step:
        return !open ? Status::no_batch : (t_ < s_.batch->T ? Status::ok : Status::batch_over);
      case Call::applied:
        return open && t_ > 0 ? Status::ok : Status::applied;
      case Call::end:
        return !open ? Status::no_batch : (t_ == s_.batch->T ? Status::ok : Status::batch_incomplete);
    }
    return Status::ok;
  }
  // A batch is begun and neither ended nor aborted, or stepped into without begin_batch (after setup
  // or abort_batch, where step() works at once).
  bool open() const { return s_.batch && (open_ || (t_ > 0 && t_ <= s_.batch->T)); }

  void begin_batch() {
    open_ = true;
    t_ = 0;
    next_critical_ = 0;
    ep_ = 0;
    move_ = 0;
    s_.counts = StepCounts{};
    u_last_.setZero(inputs_);
    up_last_.setZero(inputs_);
    verdict_ = Status::ok;
    s_.dy.setZero();
    s_.v.setZero();
    limiter_.begin_batch();
  }

  // y = y(t,k) measured; returns u(t,k). Past t = T-1 it returns 0 and changes nothing. (SISO)
  Scalar step(Scalar y) {
    static_assert(siso, "step(y) is SISO: step(y, u) reads ny outputs and writes nu inputs");
    Scalar u;
    step_(&y, &u);
    return u;
  }

  // y: the ny outputs y(t,k) measured; writes the nu inputs u(t,k). Past t = T-1 it writes zeros
  // and changes nothing.
  void step(const Scalar* y, Scalar* u) { step_(y, u); }

  // The input the actuator really applied at the last step of this batch (saturated, rate-limited,
  // or set by hand): written into the batch memory, u(t,k), which is what the next steps (the free
  // response of eq. 19 and the rate bound) and the next batch learn from. The same as writing
  // batch.u[t] between step() calls. Status::applied before the batch's first step, after its end,
  // or for a u that is not finite or beyond signal_limit (as a measurement); nothing changes then. Such a value
  // written into batch.u directly is no input either: the next step (or end_batch) puts the command
  // back and counts a fault.
  // With nu inputs: u holds all nu of them, each under the rule (none is written unless all pass).
  Status applied(const Scalar* u) {
    if (!s_.batch) return Status::not_ready;
    if (t_ == 0 || t_ > s_.batch->T) return Status::applied;
    for (Index i = 0; i < inputs_; ++i)
      if (!(std::abs(u[i]) <= limit_)) return Status::applied;  // NaN too
    for (Index i = 0; i < inputs_; ++i) s_.batch->u[(t_ - 1) * inputs_ + i] = u[i];
    return Status::ok;
  }
  Status applied(Scalar u) {
    static_assert(siso, "applied(u) is SISO: applied(u) with nu values");
    return applied(&u);
  }

  // y = y(T,k), the last output of the batch; returns E_p(k) of eq. (25) (summed over the outputs),
  // NaN when a critical output could not be measured, or when called before all T steps.
  Scalar end_batch(Scalar y) {
    static_assert(siso, "end_batch(y) is SISO: end_batch(y) with ny values");
    return end_batch(&y);
  }
  Scalar end_batch(const Scalar* y) {
    if (!s_.batch || t_ != s_.batch->T) return std::numeric_limits<Scalar>::quiet_NaN();
    for (Index i = 0; i < ins(); ++i)  // the next batch learns from an applied input
      if (s_.batch->u[(t_ - 1) * ins() + i] != u_last_[i]) take_applied(t_ - 1, i);
    measure(s_.batch->T, y);
    t_ = s_.batch->T + 1;
    open_ = false;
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
  // Beside the guard, the supervisor (Settings::window, tolerance, growth), for what the level
  // misses, while E_p is above tolerance * sum y_r^2 (below it the run has converged):
  // Status::rising when E_p rose in each of the last `window` batches to more than `growth` times
  // the best E_p so far (a constrained loop whose inputs cannot overflow grows so); Status::stalled
  // when the inputs stood still (Tolerances::still) in each of the last `window` batches while E_p
  // did not fall by Defaults::stall_fall (bounds that keep the targets out of reach, a model the
  // plant has left). Divergence first, then growth, then a stall; a window of 0 turns both off.
  // Counted from setup; one addition a step (the moves), a pass over the batch's inputs and a few
  // comparisons at end_batch.
  Status batch_status() const { return verdict_; }
  Scalar level() const { return level_; }  // the guard's level: sum y_r^2, or the first E_p if larger

  // Undoes the open batch: y(.,k-1), u(.,k-1), r(.,k) back as they were before begin_batch(), bit
  // for bit, and the controller between batches, so that the next batch (begin_batch) is as if this
  // one never ran; step() works at once too, as after begin_batch. Costs the
  // batch's undo storage (Batch::undo_size() values, 3T+2 for SISO; Status::no_undo without it) and
  // at most as many copies. Between batches (after end_batch) there is nothing to undo: ok, nothing changes.
  Status abort_batch() {
    if (!s_.batch) return Status::not_ready;
    Scalar* undo = undo_;
    if (!undo) return Status::no_undo;
    const Index T = s_.batch->T, p = outputs_, q = inputs_;
    if (t_ > T) return Status::ok;
    for (Index t = 0; t < t_; ++t) {  // samples 0..t_-1 were measured (y, r) and stepped (u)
      for (Index j = 0; j < p; ++j) {
        s_.batch->y[t * p + j] = undo[t * p + j];
        s_.batch->r[t * p + j] = undo[(T + 1 + t) * p + j];
      }
      for (Index i = 0; i < q; ++i) s_.batch->u[t * q + i] = undo[2 * (T + 1) * p + t * q + i];
    }
    begin_batch();
    open_ = false;  // (step() works at once, as after begin_batch, for a loop that restarts now)
    return Status::ok;
  }

  // Between batches: the gains for another model of the same orders (an adaptive estimate,
  // adaptive.hpp), computed as setup computes them into the caller's `scratch`, then swapped in.
  // Anything but ok leaves the gains as they were. Fixed sizes: no heap; dynamic sizes allocate
  // scratch the first time.
  Status update_model(const Model& model, const TuningT& tuning, GainsT& scratch) {
    if (!s_.batch) return Status::not_ready;
    if (model.outputs() != outputs_ || model.inputs() != inputs_ || model.order_a() * outputs_ != s_.dy.size() ||
        (model.order_b() - 1) * inputs_ != s_.v.size())
      return Status::bad_size;
    const Status s = make_gains(scratch, model, tuning, s_.batch->T, limiter_.active());
    if (s == Status::ok) {
      std::swap(s_.gains, scratch);
      limiter_.model_changed(model);
    }
    return s;
  }

  Index faults() const { return s_.counts.faults; }    // samples of this batch whose fallback was used
  Index relaxed() const { return s_.counts.relaxed; }  // samples of this batch whose bounds were relaxed (§10)
  // Samples of this batch whose output limits admitted no solution with the input bounds (the soft problem).
  Index predicted() const { return s_.counts.predicted; }
  // Outputs y_o(t,k) of this batch measured past their limits (Constraints::y_min, y_max).
  Index measured() const { return s_.counts.measured; }
  Index time() const { return t_; }
  Index outputs() const { return outputs_; }
  Index inputs() const { return inputs_; }
  const GainsT& gains() const { return s_.gains; }  // once setup() returned ok
  const Batch<Scalar>& batch() const {              // once setup() returned ok
    eigen_assert(s_.batch.has_value());
    return *s_.batch;
  }

 private:
  Status setup_(const Model& model, const TuningT& tuning, const Task<Scalar>& task, const Batch<Scalar>& batch,
                const Settings<Scalar>& settings, const Constraints<Scalar>* constraints) {
    s_.batch.reset();
    undo_ = nullptr;
    const Status as = LimiterT::admits(constraints);
    if (as != Status::ok) return as;
    const Status ds = GainsT::check(model, tuning);
    if (ds != Status::ok) return ds;
    const Status ts = task.check();
    if (ts != Status::ok) return ts;
    if (task.ny != model.outputs() || batch.nu != model.inputs() || (ny != Dynamic && model.outputs() != ny) ||
        (nu != Dynamic && model.inputs() != nu))
      return Status::channels;
    const Status bs = batch.check(task);
    if (bs != Status::ok) return bs;
    const Status ms = settings.start == Start::memory ? batch.check_memory(task) : Status::ok;
    if (ms != Status::ok) return ms;
    const Status ss = settings.check(task.ny);
    if (ss != Status::ok) return ss;
    Scalar level = 0;  // sum y_r^2 <= max / 8 (Task::check)
    for (Index i = 0; i < task.s; ++i) level += task.values[i] * task.values[i];
    if (!(settings.tolerance * level < std::numeric_limits<Scalar>::infinity()))
      return Status::supervision;  // the supervisor's floor overflows in this precision
    const Status cs = limiter_.setup(constraints, task.T, tuning.S.rows() / model.inputs(), model.inputs(),
                                     model.outputs(), tuning.Q.rows() / model.outputs());
    if (cs != Status::ok) return cs;
    const Status gs = make_gains(s_.gains, model, tuning, task.T, limiter_.active());  // eqs. (18)-(22), once
    limiter_.model_changed(model);
    if (gs != Status::ok) return gs;
    task_ = task;
    outputs_ = model.outputs();
    inputs_ = model.inputs();
    horizon_ = s_.gains.k.rows() / outputs_;
    limit_ = signal_limit<Scalar>(task.s);
    s_.batch.emplace(batch);
    undo_ = batch.undo;
    if (settings.start == Start::rest) s_.batch->reset();
    pin_targets(task_, s_.batch->r);
    lambda_.resize(outputs_);
    for (Index j = 0; j < outputs_; ++j)  // fixed: lambda = 0 in eq. (7)
      lambda_[j] = settings.reference == ReferenceMode::updating ? settings.rate(j) : Scalar(0);
    factor_ = settings.divergence;
    s_.dy.setZero(model.order_a() * outputs_);
    s_.v.setZero((model.order_b() - 1) * inputs_);
    moves_.resize(inputs_);
    dys_.resize(outputs_);
    judged_ = false;
    level_ = level;
    window_ = settings.window;
    growth_ = settings.growth;
    floor_ = settings.tolerance * level_;
    last_ep_ = best_ = std::numeric_limits<Scalar>::infinity();
    rises_ = still_ = 0;
    begin_batch();
    open_ = false;  // between batches; step() works at once all the same
    return Status::ok;
  }

  // The step, inlined into both forms (the SISO one keeps y and u in registers).
  EIGEN_ALWAYS_INLINE void step_(const Scalar* y, Scalar* u_out) {
    const Index q = ins();
    if (!s_.batch || t_ >= s_.batch->T) {  // never set up (no memory to read), or past the batch
      for (Index i = 0; i < q; ++i) u_out[i] = Scalar(0);
      return;
    }
    const Index t = t_, p = outs();
    Batch<Scalar>& b = *s_.batch;
    if (undo_) {  // sample t of y(.,k-1), r(.,k), u(.,k-1), before measure() and eq. (9) overwrite it
      const Index T = b.T;
      for (Index j = 0; j < p; ++j) {
        undo_[t * p + j] = b.y[t * p + j];
        undo_[(T + 1 + t) * p + j] = b.r[t * p + j];
      }
      for (Index i = 0; i < q; ++i) undo_[2 * (T + 1) * p + t * q + i] = b.u[t * q + i];
    }
    if (t > 0)
      for (Index i = 0; i < q; ++i)  // an applied input: the free response remembers it
        if (b.u[(t - 1) * q + i] != u_last_[i] && take_applied(t - 1, i) && s_.v.size() > 0)
          s_.v[i] = b.u[(t - 1) * q + i] - up_last_[i];
    const bool measured = measure(t, y);
    const Index NN = N != Dynamic ? Index(N) : horizon_;
    const Index h = NN < b.T - t ? NN : b.T - t;  // N_t = min(N, T - t)
    typename Sz::VecU own;                        // v(t,k), pushed once every input has it
    typename Sz::VecU& moves = moves_(own);       // (a dynamic nu: the room setup sized)
    bool finite_all = true;
    for (Index i = 0; i < q; ++i) {
      const Index col = (h - 1) * q + i;
      Scalar v = 0;
      if (measured) {
        // eq. (23): v_i(t,k) = row i of K_t . (r(t+1..t+N_t, k) - F(t,k) - H(t,k)), F folded in,
        // and the learning gain too (setup scales the gains by gamma); the applied increment is
        // what the free response of eq. (19) remembers.
        v = s_.gains.k.col(col).head(h * p).dot(b.r.segment((t + 1) * p, h * p) - b.y.segment((t + 1) * p, h * p)) -
            s_.gains.cy.col(col).dot(s_.dy) - s_.gains.cv.col(col).dot(s_.v);
      }
      const Scalar up = b.u[t * q + i];           // u_i(t,k-1)
      Scalar u = up + v;                          // eq. (9)
      const bool finite = std::abs(u) <= limit_;  // NaN compares false
      if (!finite) {                   // overflow, or beyond signal_limit as an input may not be: fall back to u(t,k-1)
        if (measured && finite_all) {  // one fault per sample, however many of its inputs overflowed
          ++s_.counts.faults;
          ++s_.counts.overflows;
        }
        v = 0;
        u = up;
        finite_all = false;
      }
      moves[i] = v;
      u_out[i] = u;
      up_last_[i] = up;
    }
    // An input that overflowed makes the whole sample fall back, as a lost output does (conventions
    // §8): every input keeps u(t,k-1), the sample's QP being unsolvable without that input's move.
    if constexpr (nu != 1)
      if (!finite_all)
        for (Index i = 0; i < q; ++i) {
          moves[i] = 0;
          u_out[i] = up_last_[i];
        }
    // The limiter on every input at once (the sample's QP couples them): u_out becomes u(t,k),
    // moves the increments applied.
    limiter_.limit(s_, t, h, measured && finite_all, u_out, moves.data());
    for (Index i = 0; i < q; ++i) {
      const Scalar u = u_out[i];
      move_ += std::abs(moves[i]);  // the supervisor's still batch (batch_status)
      b.u[t * q + i] = u;
      u_last_[i] = u;
    }
    push_front(s_.v, moves, q);
    t_ = t + 1;
  }

  // The input i the caller wrote at sample t, the last stepped one, over the command u_last_: kept if
  // finite and within signal_limit; else the command is put back and the sample counts as a fault (false).
  bool take_applied(Index t, Index i) {
    Scalar& u = s_.batch->u[t * ins() + i];
    if (std::abs(u) <= limit_) {
      // The applied move replaces the commanded one the step counted (|u_last_ - up_last_|).
      move_ += std::abs(u - up_last_[i]) - std::abs(u_last_[i] - up_last_[i]);
      return true;
    }
    u = u_last_[i];
    ++s_.counts.faults;
    return false;
  }

  // The divergence guard (batch_status): after each batch, against the level (see batch_status).
  void judge() {
    if (s_.counts.overflows > 0) {
      verdict_ = Status::diverging;
      return;
    }
    if (!(ep_ == ep_)) return;                   // NaN: a lost critical measurement, counted as a fault
    if (!judged_ && ep_ > level_) level_ = ep_;  // the first finite E_p since setup
    if (judged_ && level_ > 0 && ep_ > factor_ * level_) verdict_ = Status::diverging;
    judged_ = true;
    supervise();
  }

  // The supervisor (batch_status): growth against the best E_p so far, then a stall.
  void supervise() {
    rises_ = ep_ > last_ep_ ? rises_ + 1 : 0;
    last_ep_ = ep_;
    if (ep_ < best_) best_ = ep_;
    const bool above = ep_ > floor_;
    Scalar size = 0;  // sum |u(t,k)|, once a batch (the step counts only the moves)
    for (Index t = 0; t < s_.batch->u.size(); ++t) size += std::abs(s_.batch->u[t]);
    if (!above || move_ > Scalar(Tolerances::still) * std::numeric_limits<Scalar>::epsilon() * size)
      still_ = 0;
    else if (still_++ == 0)
      ep_still_ = ep_;  // E_p of the first still batch
    if (window_ == 0 || verdict_ != Status::ok || !above) return;
    if (rises_ >= window_ && ep_ > growth_ * best_)
      verdict_ = Status::rising;
    else if (still_ >= window_ && ep_ > Scalar(Defaults::stall_fall) * ep_still_)
      verdict_ = Status::stalled;
  }

  // The gains of the step for h = 1..min(N, T): eqs. (18)-(22), and the learning gain folded in
  // (u = u(t,k-1) + gamma v: eq. 23 is linear, so its gains are scaled).
  static Status make_gains(GainsT& gains, const Model& model, const TuningT& tuning, Index T, bool full) {
    const Status gs = gains.compute(model, tuning, T, full);
    if (gs == Status::ok && tuning.gamma != Scalar(1)) gains.scale(tuning.gamma);
    return gs;
  }

  // Records y(t,k), output by output: dy(t) for the free response, E_p at a critical point, and
  // eq. (7) in place, since r(t,k) is not needed again in batch k. A y_j that is not finite, or
  // beyond signal_limit (E_p could overflow), is a lost measurement: y_j(t,k-1) is kept (dy_j = 0).
  // Whether every output was measured: a sample with any output lost falls back to u(t,k-1) for
  // every input and counts one fault (conventions §8); its measured outputs are recorded all the same.
  bool measure(Index t, const Scalar* y) {
    const Index p = outs();
    Batch<Scalar>& b = *s_.batch;
    // dy(t), pushed once every output has it: a local (stores into the history would alias the
    // members), or for a dynamic ny the room setup sized.
    typename Sz::VecY own;
    typename Sz::VecY& dy = dys_(own);
    bool all = true;
    for (Index j = 0; j < p; ++j) {
      const bool critical = next_critical_ < task_.s && task_.times[next_critical_] == t &&
                            (ny == 1 || task_.output(next_critical_) == j);
      if (critical) ++next_critical_;
      if (!(std::abs(y[j]) <= limit_)) {  // NaN compares false
        all = false;
        dy[j] = Scalar(0);
        if (critical) ep_ = std::numeric_limits<Scalar>::quiet_NaN();
        continue;
      }
      dy[j] = y[j] - b.y[t * p + j];
      b.y[t * p + j] = y[j];
      limiter_.observe(s_, t, j, y[j]);  // an output limit broken (the limiter's count)
      if (critical) {
        const Scalar e = task_.values[next_critical_ - 1] - y[j];  // y_r(t_i) - y(t_i,k), eq. (25)
        ep_ += e * e;
      } else if (t >= 1) {
        Scalar& r = b.r[t * p + j];
        r += lambda_[j] * (r - y[j]);  // eq. (7), lambda(t) = lambda0 off the points (8)
      }
    }
    push_front(s_.dy, dy, p);
    if (!all) ++s_.counts.faults;
    return all;
  }

  // The outputs and inputs, known at compile time unless Dynamic.
  Index outs() const { return ny != Dynamic ? Index(ny) : outputs_; }
  Index ins() const { return nu != Dynamic ? Index(nu) : inputs_; }

  StateT s_;  // the gains, the batch memory's view, the past increments, the counts
  Task<Scalar> task_{};
  Index outputs_ = ny == Dynamic ? 1 : ny, inputs_ = nu == Dynamic ? 1 : nu;
  Index horizon_ = 0;           // N (the gains' rows hold min(N, T) samples)
  typename Sz::VecY lambda_{};  // eq. (8)'s rate of each output: lambda0, 0 for the fixed reference
  Scalar* undo_ = nullptr;      // Batch::undo, or null
  Scalar limit_ = 0;            // signal_limit(s)
  Status status_ = Status::not_ready;
  Index t_ = 0, next_critical_ = 0;
  typename Sz::VecU u_last_{}, up_last_{};  // the last step's u(t,k) and u(t,k-1): an applied input differs
  LimiterT limiter_;
  Scalar ep_ = 0;
  // The divergence guard: its factor (Settings::divergence), the level (sum y_r^2, or the first E_p if larger), whether
  // a finite E_p has set it, the verdict.
  Scalar factor_ = Scalar(Defaults::divergence), level_ = 0;
  // The supervisor: its settings (floor_ = tolerance * sum y_r^2), the batch's input moves (sum |u(t,k)
  // - u(t,k-1)|), the run's last and best E_p, the batches rising and still in a row, E_p when they got still.
  Index window_ = Defaults::window, rises_ = 0, still_ = 0;
  Scalar growth_ = Scalar(Defaults::growth), floor_ = 0, move_ = 0, last_ep_ = 0, best_ = 0, ep_still_ = 0;
  bool judged_ = false, open_ = false;
  // The step's v(t,k) and measure()'s dy(t) when nu, ny are dynamic; empty when fixed (beside the
  // flags, in their padding).
  SampleRoom<typename Sz::VecU> moves_;
  SampleRoom<typename Sz::VecY> dys_;
  Status verdict_ = Status::ok;
};

}  // namespace ipilc
