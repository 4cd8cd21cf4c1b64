// The controller's limiter policy (its last template parameter): what becomes of the input that the
// unconstrained law of eq. (23) gives before the step writes and returns it.
//   NoLimiter (the default): nothing; setup refuses bounds (Status::unbounded).
//   QpLimiter: actuator limits (conventions §10); the sample's QP (detail/qp.hpp) whenever V*, the
//              unconstrained optimum of the horizon's moves, breaks a bound.
// For example ipilc::Controller<float, 2, 2, 4, 3, ipilc::QpLimiter>. A limiter is a class template
// of the controller's sizes with
//   static constexpr bool full_gains;       // it needs Gains::full (every row of K_t, and J)
//   static Status admits(const Constraints<Scalar>*);                 // before any other rule
//   Status setup(const Constraints<Scalar>*, Index T, Index Mmax);   // after the others, once
//   bool active() const;                     // bounds were given
//   void begin_batch();
//   Scalar limit(StepState&, t, N_t, solve, u, v);
// limit() gets u = u(t,k-1) + v and returns u(t,k), with v made the increment applied.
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
struct StepCounts {
  Index faults = 0, overflows = 0, relaxed = 0;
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

template <class Scalar, int n, int m, int N, int M>
class NoLimiter {
 public:
  static constexpr bool full_gains = false;
  static Status admits(const Constraints<Scalar>* c) { return c && c->any() ? Status::unbounded : Status::ok; }
  Status setup(const Constraints<Scalar>*, Index, Index) { return Status::ok; }
  bool active() const { return false; }
  void begin_batch() {}
  template <class State>
  Scalar limit(State&, Index, Index, bool, Scalar u, Scalar&) const {
    return u;
  }
};

template <class Scalar, int n, int m, int N, int M>
class QpLimiter {
 public:
  using Sz = Sizes<Scalar, n, m, N, M>;
  using State = StepState<Scalar, n, m, N, M, true>;
  static constexpr bool full_gains = true;

  static Status admits(const Constraints<Scalar>*) { return Status::ok; }

  // constraints (viewed, not copied: its values must outlive the controller): Constraints::check
  // against T, then workspace for Mmax moves. Null or none given: the unconstrained step.
  Status setup(const Constraints<Scalar>* constraints, Index T, Index Mmax) {
    on_ = false;
    if (!constraints || !constraints->any()) return Status::ok;
    const Status cs = constraints->check(T);
    if (cs != Status::ok) return cs;
    limits_ = Limits<Scalar>(*constraints);
    qp_.reserve(Mmax);
    hint_.reserve(Mmax);
    x_.setZero(Mmax);
    on_ = true;
    return Status::ok;
  }

  bool active() const { return on_; }
  void begin_batch() {
    hint_.t = -1;
    qp_.forget();
  }

  // The common case first: the whole horizon at fixed sizes, V* inside every bound (else
  // inside_fixed leaves V* in x_ for the QP: formed). solve: a measured sample whose u did not
  // overflow.
  Scalar limit(State& s, Index t, Index h, bool solve, Scalar u, Scalar& v) {
    if (!on_) return u;
    bool formed = false;
    if constexpr (n != Dynamic && Sz::mv != Dynamic && N != Dynamic && M != Dynamic)
      if (solve && h == N) {
        if (limits_.scalar() ? inside_fixed<true>(s, t, v) : inside_fixed<false>(s, t, v)) {
          qp_.forget();  // u(t,k) is V*'s, no clamp's
          return u;
        }
        formed = true;
      }
    return bound(s, t, h, solve, formed, v);
  }

 private:
  // V* of the full horizon (N_t = N, M_t = M) breaks no bound: the test of SampleQp::inside with
  // every size known at compile time (V* in a local vector, copied into x_ for bound() when the
  // test fails). Scalars: every bound one value (Limits::scalar), decided by limit(), so that each
  // copy holds only its own registers.
  template <bool Scalars>
  EIGEN_DONT_INLINE bool inside_fixed(const State& s, Index t, Scalar v) {
    const Batch<Scalar>& b = *s.batch;
    const auto &full = s.gains.full, &dy = s.dy, &vp = s.v;
    const Scalar u_last = t > 0 ? b.u[t - 1] : Scalar(0);
    constexpr Index at = (N - 1) * M;
    const Eigen::Matrix<Scalar, N, 1> e = b.r.template segment<N>(t + 1) - b.y.template segment<N>(t + 1);
    Eigen::Matrix<Scalar, M, 1> x;  // local: no store the bounds' loads must wait for
    x[0] = v;
    for (Index j = 1; j < M; ++j) {
      Scalar xj = full.k.template block<N, 1>(0, at + j).dot(e) - full.cy.template block<n, 1>(0, at + j).dot(dy);
      if constexpr (Sz::mv != 0) xj -= full.cv.template block<Sz::mv, 1>(0, at + j).dot(vp);
      x[j] = xj;
    }
    if (SampleQp<Scalar, M>::template inside_strided<Scalars>(limits_, t, M, b.u.data() + t, u_last, x)) return true;
    for (Index j = 0; j < M; ++j) x_[j] = x[j];  // (not x_ = x: GCC's -Warray-bounds misreads the packet copy)
    return false;
  }

  // The constrained step (conventions §10), after the unconstrained one: solve: the QP from V* (its
  // first move is v; formed: inside_fixed left V* in x_ and found that it breaks a bound); else the
  // fallback, u(t,k-1) moved into the bounds of sample t. Returns u(t,k) inside the kept bounds and
  // makes v the applied increment; when V* breaks no bound, u = u(t,k-1) + v and v as it came: bit
  // for bit.
  EIGEN_DONT_INLINE Scalar bound(State& s, Index t, Index h, bool solve, bool formed, Scalar& v) {
    const Batch<Scalar>& b = *s.batch;
    const auto &full = s.gains.full, &dy = s.dy, &vp = s.v;
    StepCounts& counts = s.counts;
    const Scalar up = b.u[t];
    const Scalar u_last = t > 0 ? b.u[t - 1] : Scalar(0);  // u(t-1,k), as applied
    bool relaxed = false;
    if (solve) {
      const Index MM = full.M_, Mt = h < MM ? h : MM, at = (h - 1) * MM;
      if (!formed) {
        const auto e = b.r.segment(t + 1, h) - b.y.segment(t + 1, h);  // r - H, eq. (20)
        x_[0] = v;
        for (Index j = 1; j < Mt; ++j) {  // V*_j: row j of K_t, eq. (22), with F folded in
          Scalar x = full.k.col(at + j).head(h).dot(e) - full.cy.col(at + j).dot(dy);
          if constexpr (Sz::mv != 0) x -= full.cv.col(at + j).dot(vp);
          x_[j] = x;
        }
      }
      if (x_.head(Mt).allFinite()) {
        const auto J = full.J.block(at, 0, Mt, Mt);
        const Scalar* up_t = b.u.data() + t;
        const QpOutcome o = formed ? qp_.solve_outside(limits_, t, Mt, up_t, u_last, J, x_, hint_)
                                   : qp_.solve(limits_, t, Mt, up_t, u_last, J, x_, hint_);
        if (o.untouched) {  // V* breaks no bound (SampleQp::inside): bit for bit
          qp_.forget();
          return up + v;
        }
        relaxed = o.kept != Kept::all;
        if (o.solved && std::isfinite(x_[0])) {
          const Scalar u = qp_.clamp(up + x_[0]);
          if (u != up + v) v = u - up;
          counts.relaxed += relaxed;
          return u;
        }
      } else {
        ++counts.overflows;  // a later move overflowed: as an overflow of the step's own
      }
      ++counts.faults;  // the QP did not finish (or overflowed): the fallback
    }
    relaxed = qp_.fallback(limits_, t, up, u_last) != Kept::all || relaxed;
    counts.relaxed += relaxed;
    const Scalar u = qp_.clamp(up);
    v = u - up;
    return u;
  }

  Limits<Scalar> limits_{};  // views the caller's Constraints values
  SampleQp<Scalar, M> qp_{};
  typename Sz::ScratchM x_{};                  // V* in, V out
  typename SampleQp<Scalar, M>::Hint hint_{};  // per batch: the warm start
  bool on_ = false;                            // constraints given
};

}  // namespace ipilc
