// The IPILC step (eqs. 9-23) with the updating reference (eqs. 7-8), one sample at a time.
#pragma once

#include <cmath>
#include <limits>

#include "ipilc/batch.hpp"
#include "ipilc/gains.hpp"

namespace ipilc {

// Per batch: begin_batch(); u(t) = step(y(t)) for t = 0..T-1; E_p = end_batch(y(T)).
// The step reads and overwrites the batch memory in place and allocates nothing.
template <class Scalar, int n = Dynamic, int m = Dynamic, int N = Dynamic, int M = Dynamic>
class Controller {
 public:
  using Sz = Sizes<Scalar, n, m, N, M>;
  using GainsT = Gains<Scalar, n, m, N, M>;

  // lambda0 in (-2, 0) gives the updating reference of eq. (7)-(8); lambda0 = 0 the fixed one.
  Controller(const GainsT& gains, const Batch<Scalar>& batch, Scalar lambda0)
      : gains_(gains), batch_(batch), lambda0_(lambda0), ready_(gains.status == Status::ok) {
    dy_.setZero(gains.cy.rows());
    v_.setZero(gains.cv.rows());
  }

  static Status check_lambda0(Scalar lambda0) {
    return (std::isfinite(lambda0) && lambda0 > Scalar(-2) && lambda0 <= Scalar(0)) ? Status::ok
                                                                                    : Status::lambda0;
  }

  void begin_batch() {
    t_ = 0;
    next_critical_ = 0;
    ep_ = 0;
    faults_ = 0;
    dy_.setZero();
    v_.setZero();
  }

  // y = y(t,k) measured; returns u(t,k). Past t = T-1 it returns 0 and changes nothing.
  Scalar step(Scalar y) {
    const Index t = t_;
    if (t >= batch_.T) return Scalar(0);
    const bool measured = measure(t, y);
    const Index NN = gains_.k.rows();
    const Index h = NN < batch_.T - t ? NN : batch_.T - t;  // N_t = min(N, T - t)
    Scalar v = 0;
    if (measured) {
      // eq. (23): v(t,k) = first row of K_t . (r(t+1..t+N_t, k) - F(t,k) - H(t,k)), F folded in.
      v = gains_.k.col(h - 1).head(h).dot(batch_.r.segment(t + 1, h) - batch_.y.segment(t + 1, h)) -
          gains_.cy.col(h - 1).dot(dy_) - gains_.cv.col(h - 1).dot(v_);
    }
    Scalar u = batch_.u[t] + v;  // eq. (9)
    if (!std::isfinite(u)) {     // overflow: fall back to the previous batch's input
      if (measured) ++faults_;
      v = 0;
      u = batch_.u[t];
    }
    batch_.u[t] = u;
    push_front(v_, v);
    t_ = t + 1;
    return u;
  }

  // y = y(T,k), the last output of the batch; returns E_p(k) of eq. (25), NaN when a critical
  // output could not be measured, or when called before all T steps.
  Scalar end_batch(Scalar y) {
    if (t_ != batch_.T) return std::numeric_limits<Scalar>::quiet_NaN();
    measure(batch_.T, y);
    t_ = batch_.T + 1;
    return ep_;
  }

  Index faults() const { return faults_; }  // samples of this batch whose fallback was used
  Index time() const { return t_; }
  const Batch<Scalar>& batch() const { return batch_; }

 private:
  // Records y(t,k): dy(t) for the free response, E_p at a critical time, and eq. (7) in place,
  // since r(t,k) is not needed again in batch k. A non-finite y keeps y(t,k-1) (dy = 0), and so does
  // every sample when the gains were never computed (a misconfiguration, counted as faults).
  bool measure(Index t, Scalar y) {
    const bool critical = next_critical_ < batch_.times.size() && batch_.times[next_critical_] == t;
    if (critical) ++next_critical_;
    if (!std::isfinite(y) || !ready_) {  // no gains: every sample falls back, as if not measured
      ++faults_;
      push_front(dy_, Scalar(0));
      if (critical) ep_ = std::numeric_limits<Scalar>::quiet_NaN();
      return false;
    }
    push_front(dy_, y - batch_.y[t]);
    batch_.y[t] = y;
    if (critical) {
      const Scalar e = batch_.r[t] - y;  // r(t_i) = y_r(t_i), eq. (6)
      ep_ += e * e;
    } else if (t >= 1) {
      batch_.r[t] += lambda0_ * (batch_.r[t] - y);  // eq. (7), lambda(t) = lambda0 off the points (8)
    }
    return true;
  }

  GainsT gains_;
  Batch<Scalar> batch_;
  Scalar lambda0_;
  bool ready_;  // the gains were computed
  typename Sz::VecA dy_;     // dy(t), .., dy(t-n+1)
  typename Sz::VecPastV v_;  // v(t-1), .., v(t-m+1)
  Index t_ = 0, next_critical_ = 0, faults_ = 0;
  Scalar ep_ = 0;
};

}  // namespace ipilc
