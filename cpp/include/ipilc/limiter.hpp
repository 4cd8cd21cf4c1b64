// The controller's limiter policy (its last template parameter): what becomes of the input that the
// unconstrained law of eq. (23) gives before the step writes and returns it.
//   NoLimiter (the default): nothing; setup refuses bounds (Status::unbounded).
//   QpLimiter: actuator limits (conventions §10); the sample's QP (detail/qp.hpp) whenever V*, the
//              unconstrained optimum of the horizon's moves, breaks a bound.
// For example ipilc::Controller<float, 2, 2, 4, 3, ipilc::QpLimiter>. A limiter is a class template
// of the controller's sizes (n, m, N, M, ny, nu) with
//   static constexpr bool full_gains;       // it needs Gains::full (every row of K_t, and J)
//   static Status admits(const Constraints<Scalar>*);                 // before any other rule
//   Status setup(const Constraints<Scalar>*, Index T, Index Mmax, Index nu);  // after the others, once
//   bool active() const;                     // bounds were given
//   void begin_batch();
//   void limit(StepState&, t, N_t, solve, Scalar* u, Scalar* v);
// limit() gets the nu inputs u = u(t,k-1) + v of the unconstrained law and makes them u(t,k), with v
// made the increments applied.
#pragma once

#include <cmath>
#include <optional>

#include "ipilc/batch.hpp"
#include "ipilc/constraints.hpp"
#include "ipilc/gains.hpp"
#include "ipilc/detail/qp.hpp"

namespace ipilc {

// What a batch's steps count: samples whose fallback was used (faults), the step's own overflows
// among them (the divergence guard's), samples whose bounds were relaxed (§10).
// predicted: samples whose output limits admitted no solution with the input bounds (the soft
// problem); measured: outputs y_o(t,k) measured past their limits.
struct StepCounts {
  Index faults = 0, overflows = 0, relaxed = 0, predicted = 0, measured = 0;
};

// What the controller's step keeps from sample to sample, which its limiter reads (and counts into).
template <class Scalar, int n, int m, int N, int M, bool Full, int ny = 1, int nu = 1>
struct StepState {
  using Sz = Sizes<Scalar, n, m, N, M, ny, nu>;
  using GainsT = Gains<Scalar, n, m, N, M, Full, ny, nu>;
  GainsT gains;
  std::optional<Batch<Scalar>> batch;  // a view: set by Controller::setup, no heap
  typename Sz::VecA dy;                // dy(t), .., dy(t-n+1), ny values each
  typename Sz::VecPastV v;             // v(t-1), .., v(t-m+1), nu values each
  StepCounts counts;
};

template <class Scalar, int n, int m, int N, int M, int ny = 1, int nu = 1>
class NoLimiter {
 public:
  static constexpr bool full_gains = false;
  static Status admits(const Constraints<Scalar>* c) { return c && c->any() ? Status::unbounded : Status::ok; }
  Status setup(const Constraints<Scalar>*, Index, Index, Index, Index = 1, Index = 0) { return Status::ok; }
  bool active() const { return false; }
  void begin_batch() {}
  template <class State>
  void limit(State&, Index, Index, bool, Scalar*, Scalar*) const {}
  template <class State>
  void observe(State&, Index, Index, Scalar) const {}
  template <class Model>
  void model_changed(const Model&) const {}
};

// Outputs: room for output limits at fixed sizes (QpOutputLimiter). With any size Dynamic the room is
// sized at setup, and only when output limits are given; at fixed sizes QpLimiter has none (its
// workspace stays the input bounds' alone) and refuses them (Status::output_room).
template <class Scalar, int n, int m, int N, int M, int ny, int nu, bool Outputs>
class QpLimiterOf {
 public:
  using Sz = Sizes<Scalar, n, m, N, M, ny, nu>;
  using State = StepState<Scalar, n, m, N, M, true, ny, nu>;
  static constexpr bool fixed =
      n != Dynamic && m != Dynamic && N != Dynamic && M != Dynamic && ny != Dynamic && nu != Dynamic;
  static constexpr int Rows = Outputs ? times(N, ny) : (fixed ? 0 : Dynamic);  // the most output rows
  using Qp = SampleQp<Scalar, M, nu, Rows>;
  using Model = Carima<Scalar, n, m, ny, nu>;
  using GainsT = Gains<Scalar, n, m, N, M, true, ny, nu>;
  static constexpr bool full_gains = true;

  static Status admits(const Constraints<Scalar>*) { return Status::ok; }

  // constraints (viewed, not copied: its values must outlive the controller): Constraints::check
  // against T and the inputs, then workspace for Mmax moves of each. Null or none given: the
  // unconstrained step.
  // outputs, Nmax: the outputs and the prediction horizon (the output limits' rows).
  Status setup(const Constraints<Scalar>* constraints, Index T, Index Mmax, Index inputs, Index outputs = 1,
               Index Nmax = 0) {
    on_ = false;
    if constexpr (Rows != 0) outs_.on = false;
    if (!constraints || !constraints->any()) return Status::ok;
    const Status cs = constraints->check(T, inputs, outputs);
    if (cs != Status::ok) return cs;
    if (constraints->outputs() && Rows == 0) return Status::output_room;
    limits_ = Limits<Scalar>(*constraints, inputs);
    if constexpr (Rows != 0) {
      outs_.on = constraints->outputs();
      outs_.y_min = constraints->y_min;
      outs_.y_max = constraints->y_max;
      if (outs_.on) outs_.free.setZero(Nmax * outputs);
    }
    qp_.reserve(Mmax, inputs, outs_.on ? Nmax * outputs : 0);
    hint_.reserve(Mmax * inputs);
    x_.setZero(Mmax * inputs);
    rest_.setZero(inputs);
    on_ = true;
    return Status::ok;
  }

  bool active() const { return on_; }
  // The model the gains are of (Controller::setup, update_model): with output limits, its free
  // response gives the predicted outputs (output_rows).
  void model_changed(const Model& model) {
    if constexpr (Rows != 0)
      if (outs_.on) outs_.model = model;
  }
  void begin_batch() {
    hint_.t = -1;
    qp_.forget();
  }

  // y_o(t,k) as measured (t = 1..T): past its output limit beyond rounding (Tolerances::output_ulps),
  // counted in StepCounts::measured.
  void observe(State& s, Index t, Index o, Scalar y) const {
    if constexpr (Rows != 0) observe_(s, t, o, y);
  }
  void observe_(State& s, Index t, Index o, Scalar y) const {
    if (!outs_.on || t < 1) return;
    const Index p = ny != Dynamic ? Index(ny) : s.batch->ny;
    const Scalar inf = std::numeric_limits<Scalar>::infinity(), eps = std::numeric_limits<Scalar>::epsilon();
    const Scalar lo = outs_.y_min.at(t - 1, -inf, o, p), hi = outs_.y_max.at(t - 1, inf, o, p);
    const Scalar tol = Scalar(Tolerances::output_ulps) * eps;
    s.counts.measured += (y > hi + tol * (std::abs(y) + std::abs(hi))) || (y < lo - tol * (std::abs(y) + std::abs(lo)));
  }

  // The common case first: the whole horizon at fixed sizes, V* inside every bound (else
  // inside_fixed leaves V* in x_ for the QP: formed). solve: a measured sample whose u did not
  // overflow, on any input.
  void limit(State& s, Index t, Index h, bool solve, Scalar* u, Scalar* v) {
    if (!on_) return;
    bool formed = false;
    if (!outs_.on)
      if constexpr (n != Dynamic && Sz::pv != Dynamic && N != Dynamic && M != Dynamic && ny != Dynamic && nu != Dynamic)
        if (solve && h == N) {
          // (one input: v(t,k) by value, in a register)
          const auto first = [&] {
            if constexpr (nu == 1)
              return v[0];
            else
              return static_cast<const Scalar*>(v);
          }();
          if (limits_.scalar() ? inside_fixed<true>(s, t, first) : inside_fixed<false>(s, t, first)) {
            qp_.forget();  // u(t,k) is V*'s, no clamp's
            return;
          }
          formed = true;
        }
    bound(s, t, h, solve, formed, u, v);
  }

 private:
  // u(t-1,k), as applied (0 at t = 0: every batch starts at rest): one value (SISO) or nu.
  auto last_inputs(const Batch<Scalar>& b, Index t) const {
    if constexpr (nu == 1)
      return t > 0 ? b.u[t - 1] : Scalar(0);
    else
      return t > 0 ? b.u.data() + (t - 1) * (nu != Dynamic ? Index(nu) : b.nu) : rest_.data();
  }

  // V* of the full horizon (N_t = N, M_t = M) breaks no bound: the test of SampleQp::inside with
  // every size known at compile time (V* in a local vector, copied into x_ for bound() when the
  // test fails). Scalars: every bound one value at every sample (Limits::scalar), decided by
  // limit(), so that each copy holds only its own registers. V* is time-major (move j nu + i), its
  // first nu moves v.
  template <bool Scalars, class First>
  EIGEN_DONT_INLINE bool inside_fixed(const State& s, Index t, First v) {
    const Batch<Scalar>& b = *s.batch;
    const auto &full = s.gains.full, &dy = s.dy, &vp = s.v;
    constexpr Index at = (N - 1) * Sz::Mu;
    const Eigen::Matrix<Scalar, Sz::Ny, 1> e =
        b.r.template segment<Sz::Ny>((t + 1) * ny) - b.y.template segment<Sz::Ny>((t + 1) * ny);
    Eigen::Matrix<Scalar, Sz::Mu, 1> x;  // local: no store the bounds' loads must wait for
    for (Index i = 0; i < nu; ++i) x[i] = Qp::last_of(v, i);
    for (Index j = nu; j < Sz::Mu; ++j) {
      Scalar xj =
          full.k.template block<Sz::Ny, 1>(0, at + j).dot(e) - full.cy.template block<Sz::na, 1>(0, at + j).dot(dy);
      if constexpr (Sz::pv != 0) xj -= full.cv.template block<Sz::pv, 1>(0, at + j).dot(vp);
      x[j] = xj;
    }
    if (Qp::template inside_strided<Scalars>(limits_, t, M, b.u.data() + t * nu, last_inputs(b, t), x)) return true;
    for (Index j = 0; j < Sz::Mu; ++j) x_[j] = x[j];  // (not x_ = x: GCC's -Warray-bounds misreads the packet copy)
    return false;
  }

  // The constrained step (conventions §10), after the unconstrained one: solve: the QP from V* (its
  // first nu moves are v; formed: inside_fixed left V* in x_ and found that it breaks a bound); else
  // the fallback, u(t,k-1) moved into the bounds of sample t. Makes u(t,k) inside the kept bounds
  // and v the applied increments; when V* breaks no bound, u = u(t,k-1) + v and v as they came:
  // bit for bit.
  EIGEN_DONT_INLINE void bound(State& s, Index t, Index h, bool solve, bool formed, Scalar* u, Scalar* v) {
    const Batch<Scalar>& b = *s.batch;
    const auto &full = s.gains.full, &dy = s.dy, &vp = s.v;
    StepCounts& counts = s.counts;
    const Index p = ny != Dynamic ? Index(ny) : b.ny, q = nu != Dynamic ? Index(nu) : b.nu;
    const Scalar* up = b.u.data() + t * q;  // u(t,k-1) of every input
    const auto u_last = last_inputs(b, t);
    bool relaxed = false;
    if (solve) {
      const Index MM = full.M_, Mt = h < MM ? h : MM, nv = Mt * q, at = (h - 1) * MM * q;
      if (!formed) {
        const auto e = b.r.segment((t + 1) * p, h * p) - b.y.segment((t + 1) * p, h * p);  // r - H, eq. (20)
        for (Index i = 0; i < q; ++i) x_[i] = v[i];
        for (Index j = q; j < nv; ++j) {  // V*_j: row j of K_t, eq. (22), with F folded in
          Scalar x = full.k.col(at + j).head(h * p).dot(e) - full.cy.col(at + j).dot(dy);
          if constexpr (Sz::pv != 0) x -= full.cv.col(at + j).dot(vp);
          x_[j] = x;
        }
      }
      if (x_.head(nv).allFinite()) {
        const auto J = full.J.block(at, 0, nv, nv);
        if (outs_.on) output_rows(s, t, h, Mt);
        const QpOutcome o = formed ? qp_.solve_outside(limits_, t, Mt, up, u_last, J, x_, hint_)
                                   : qp_.solve(limits_, t, Mt, up, u_last, J, x_, hint_);
        if (o.untouched) {  // V* breaks no bound (SampleQp::inside): bit for bit
          qp_.forget();
          return;
        }
        relaxed = o.kept != Kept::all;
        bool finite = true;
        for (Index i = 0; i < q; ++i) finite = finite && std::isfinite(x_[i]);
        if (o.solved && finite) {
          counts.predicted += o.soft;  // (an unfinished QP is a fault, counted once below)
          for (Index i = 0; i < q; ++i) {
            const Scalar ui = qp_.clamp(up[i] + x_[i], i);
            if (ui != up[i] + v[i]) v[i] = ui - up[i];
            u[i] = ui;
          }
          counts.relaxed += relaxed;
          return;
        }
      } else {
        ++counts.overflows;  // a later move overflowed: as an overflow of the step's own
      }
      ++counts.faults;  // the QP did not finish (or overflowed): the fallback
    }
    relaxed = qp_.fallback(limits_, t, up, u_last) != Kept::all || relaxed;
    counts.relaxed += relaxed;
    for (Index i = 0; i < q; ++i) {
      u[i] = qp_.clamp(up[i], i);
      v[i] = u[i] - up[i];
    }
  }

  // The output rows of sample t for the QP (SampleQp::OutputRows): for j = 1..h and output o,
  //   y_hat(t+j) = y(t+j,k-1) + F + G V      (eqs. 17-20)
  // with F from the free-response maps (FullGains::fy, fv) and G from the Markov blocks g (eq. 18),
  // over the M_t moves. A row with no finite bound is left out, and so is one that no move reaches
  // (G's row zero: within a dead time, the prediction is the same whatever the moves).
  void output_rows(const State& s, Index t, Index h, Index Mt) {
    if constexpr (Rows != 0) output_rows_(s, t, h, Mt);
  }
  void output_rows_(const State& s, Index t, Index h, Index Mt) {
    const Batch<Scalar>& b = *s.batch;
    const auto& g = s.gains.g;
    const Index p = ny != Dynamic ? Index(ny) : b.ny, q = nu != Dynamic ? Index(nu) : b.nu;
    const Scalar inf = std::numeric_limits<Scalar>::infinity();
    auto& out = qp_.outputs();
    auto& free = outs_.free;
    GainsT::free_response(outs_.model, s.dy, s.v, free.head(h * p));  // F of eq. (19), every row
    Index rows = 0;
    for (Index j = 1; j <= h; ++j)
      for (Index o = 0; o < p; ++o) {
        const Scalar lo = outs_.y_min.at(t + j - 1, -inf, o, p), hi = outs_.y_max.at(t + j - 1, inf, o, p);
        if (lo == -inf && hi == inf) continue;
        bool reached = false;
        for (Index i = 0; i < Mt; ++i)
          for (Index c = 0; c < q; ++c) {
            const Scalar gv = i < j ? g((j - 1 - i) * p + o, c) : Scalar(0);
            out.g(rows, i * q + c) = gv;
            reached = reached || gv != Scalar(0);
          }
        if (!reached) continue;
        out.f[rows] = b.y[(t + j) * p + o] + free[(j - 1) * p + o];  // H + F
        out.lo[rows] = lo;
        out.hi[rows] = hi;
        ++rows;
      }
    out.rows = rows;
  }

  Limits<Scalar> limits_{};  // views the caller's Constraints values
  // The output limits (with room for them): their views, whether given, the model of the gains and
  // the free response F of the horizon (N_t ny values).
  struct OutputLimits {
    Bound<Scalar> y_min{}, y_max{};
    bool on = false;
    Model model{};
    Eigen::Matrix<Scalar, Dynamic, 1, Eigen::ColMajor, Rows == 0 ? 1 : Rows, 1> free{};
  };
  struct NoOutputLimits {
    static constexpr bool on = false;
  };
  std::conditional_t<Rows != 0, OutputLimits, NoOutputLimits> outs_{};
  Qp qp_{};
  typename Sz::ScratchM x_{};  // V* in, V out
  typename Qp::Hint hint_{};   // per batch: the warm start
  typename Sz::VecU rest_{};   // zeros: u(-1,k) of every input (its size: nu)
  bool on_ = false;            // constraints given
};

// The limiter of actuator limits (conventions §10): input bounds, and output limits where the sizes
// are Dynamic. QpOutputLimiter: with room for output limits at fixed sizes too.
template <class Scalar, int n, int m, int N, int M, int ny = 1, int nu = 1>
using QpLimiter = QpLimiterOf<Scalar, n, m, N, M, ny, nu, false>;
template <class Scalar, int n, int m, int N, int M, int ny = 1, int nu = 1>
using QpOutputLimiter = QpLimiterOf<Scalar, n, m, N, M, ny, nu, true>;

}  // namespace ipilc
