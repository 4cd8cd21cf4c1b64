// Adaptive IPILC: the model learns between batches, by recursive least squares on the iteration
// increments of eq. (11), A dy = B v (a disturbance that repeats every batch cancels in them).
#pragma once

#include <cmath>
#include <limits>

#include "ipilc/controller.hpp"

namespace ipilc {

// Settings of the estimator (constant description).
template <class Scalar>
struct RlsSettings {
  Scalar forgetting = Scalar(Defaults::forgetting);                  // in (0, 1], per batch
  Scalar initial_covariance = Scalar(Defaults::initial_covariance);  // P(0) = c I
  Scalar min_information = Scalar(Defaults::min_information);        // below: the batch is not learnt from

  Status check() const {
    const bool ok = forgetting > Scalar(0) && forgetting <= Scalar(1) && std::isfinite(initial_covariance) &&
                    initial_covariance > Scalar(0) && std::isfinite(min_information) && min_information >= Scalar(0);
    return ok ? Status::ok : Status::adaptation;
  }
};

// Recursive least squares for theta = [a1..an, b1..bm] of dy(t) = phi(t)' theta + e(t), with
// phi(t) = [-dy(t-1), .., -dy(t-n), v(t-1), .., v(t-m)] (zero before t = 0: every batch from rest):
//   K = P phi / (1 + phi' P phi),  theta += K (dy(t) - phi' theta),  P -= K phi' P.
// A batch is staged: end() keeps it (then P /= forgetting) or, when it carried no information
// (sum of phi' P phi below min_information), undoes it. No heap after reset(); bounded work.
template <class Scalar, int n = Dynamic, int m = Dynamic>
class Rls {
 public:
  static constexpr int p = n == Dynamic || m == Dynamic ? Dynamic : n + m;
  using Vec = Eigen::Matrix<Scalar, p, 1>;
  using Mat = Eigen::Matrix<Scalar, p, p>;
  using Model = Carima<Scalar, n, m>;

  void reset(const Model& model, Scalar initial_covariance) {
    na_ = model.order_a();
    const Index pp = na_ + model.order_b();
    theta_.resize(pp);
    theta_ << model.a, model.b;
    P_.setIdentity(pp, pp);
    P_ *= initial_covariance;
    phi_.setZero(pp);
    Pphi_.setZero(pp);
    gain_.setZero(pp);
    saved_theta_ = theta_;
    saved_P_ = P_;
    information_ = 0;
  }

  // A batch starts from rest; what it learns is staged until end().
  void begin() {
    phi_.setZero();
    saved_theta_ = theta_;
    saved_P_ = P_;
    information_ = 0;
  }

  // The measured increment dy(t): one equation.
  void sample(Scalar dy) {
    Pphi_.noalias() = P_ * phi_;
    const Scalar q = phi_.dot(Pphi_);
    information_ += q;
    gain_ = Pphi_ / (Scalar(1) + q);
    theta_ += gain_ * (dy - phi_.dot(theta_));
    // P -= K phi' P = gain Pphi': symmetric, so one triangle is computed and mirrored (exactly
    // symmetric whatever the rounding).
    for (Index j = 0; j < P_.cols(); ++j)
      for (Index i = 0; i <= j; ++i) P_(j, i) = P_(i, j) -= gain_[i] * Pphi_[j];
    push_dy(-dy);
  }

  // The applied v(t-1) in place of the one input() was given (an applied input reported after the step).
  void replace_input(Scalar v) { phi_[na_] = v; }

  // A lost measurement: no equation; dy(t) = 0 in the history, as the controller takes it.
  void skip() { push_dy(Scalar(0)); }

  // The applied increment v(t) = u(t,k) - u(t,k-1).
  void input(Scalar v) {
    auto past_v = phi_.tail(phi_.size() - na_);  // v(t-1), .., v(t-m)
    push_front(past_v, v);
  }

  // End of a batch: true if it was kept (learnt from), false if undone for want of information.
  // Forgetting divides P by the factor only while its trace stays within that of P(0), so that P
  // cannot wind up through batches that carry little information (a bounded-trace RLS).
  bool end(const RlsSettings<Scalar>& s) {
    if (!(information_ >= s.min_information)) {
      abort();
      return false;
    }
    if (P_.trace() / s.forgetting <= s.initial_covariance * Scalar(P_.rows())) P_ /= s.forgetting;
    return true;
  }

  // An aborted (or unusable) batch: as if it never ran, and begun again.
  void abort() {
    theta_ = saved_theta_;
    P_ = saved_P_;
    begin();
  }

  Model model() const { return Model{theta_.head(na_), theta_.tail(theta_.size() - na_)}; }
  const Vec& theta() const { return theta_; }
  const Mat& covariance() const { return P_; }

 private:
  void push_dy(Scalar x) {  // -dy(t-1), .., -dy(t-n)
    auto past_dy = phi_.head(na_);
    push_front(past_dy, x);
  }

  Index na_ = 0;
  Vec theta_, phi_, saved_theta_, Pphi_, gain_;  // Pphi_, gain_: scratch of sample()
  Mat P_, saved_P_;
  Scalar information_ = 0;
};

// The controller with its model estimated between batches: the same interface as Controller
// (setup, begin_batch, step, end_batch, abort_batch), plus the model in use and two counts. Given
// no RlsSettings it adapts nothing and is the Controller, to the bit.
template <class Scalar, int n = Dynamic, int m = Dynamic, int N = Dynamic, int M = Dynamic,
          template <class, int, int, int, int, int, int> class Limiter = NoLimiter>
class Adaptive {
 public:
  using Ctl = Controller<Scalar, n, m, N, M, Limiter>;
  using Model = Carima<Scalar, n, m>;
  using TuningT = Tuning<Scalar, N, M>;

  // Controller::setup, then the estimator from the model (rls = nullptr: no adaptation).
  Status setup(const Model& model, const TuningT& tuning, const Task<Scalar>& task, const Batch<Scalar>& batch,
               const Settings<Scalar>& settings = {}, const Constraints<Scalar>* constraints = nullptr,
               const RlsSettings<Scalar>* rls = nullptr) {
    adapt_ = false;
    status_ = rls ? rls->check() : Status::ok;
    if (status_ == Status::ok) status_ = ctl_.setup(model, tuning, task, batch, settings, constraints);
    if (status_ != Status::ok) return status_;  // not ready: step 0, end_batch NaN (as Controller)
    model_ = model;
    tuning_ = tuning;
    if (rls) {
      settings_ = *rls;
      rls_.reset(model, rls->initial_covariance);
      adapt_ = true;
    }
    unexcited_ = rejected_ = faulty_ = 0;
    tainted_ = false;
    return status_;
  }

  Status status() const { return status_; }
  Status expect(Call call) const { return status_ == Status::ok ? ctl_.expect(call) : Status::not_ready; }
  bool open() const { return status_ == Status::ok && ctl_.open(); }

  void begin_batch() {
    if (status_ != Status::ok) return;
    ctl_.begin_batch();
    if (adapt_) rls_.begin();
  }

  Scalar step(Scalar y) {
    if (status_ != Status::ok) return Scalar(0);  // a failed setup: not even the previous one acts
    if (!adapt_ || ctl_.time() >= ctl_.batch().T) return ctl_.step(y);
    const Index t = ctl_.time();
    const Batch<Scalar>& b = ctl_.batch();
    if (t > 0 && b.u[t - 1] != u_last_ && std::isfinite(b.u[t - 1]))  // an applied input reported (a
      rls_.replace_input(b.u[t - 1] - up_last_);                      // non-finite one: the step's fault)
    const Scalar y_prev = b.y[t], u_prev = b.u[t];
    const Scalar u = ctl_.step(y);
    learn(b.y[t] == y, y - y_prev);  // the controller keeps exactly y unless it lost the measurement
    rls_.input(u - u_prev);
    u_last_ = u;
    up_last_ = u_prev;
    return u;
  }

  // E_p of the batch, as Controller::end_batch; then the estimate: kept or undone, and used for the
  // next batch's gains unless they cannot be formed.
  Scalar end_batch(Scalar y) {
    if (status_ != Status::ok) return std::numeric_limits<Scalar>::quiet_NaN();
    if (!adapt_ || ctl_.time() != ctl_.batch().T) return ctl_.end_batch(y);
    const Index T = ctl_.batch().T;
    const Scalar y_prev = ctl_.batch().y[T];
    const Scalar ep = ctl_.end_batch(y);
    learn(ctl_.batch().y[T] == y, y - y_prev);
    // A lost measurement (a fault) keeps y(t,k-1): this batch's and the next one's increments at t
    // are then not those of eq. (11) (dy spans two batches, v one). Neither is learnt from.
    const bool faulty = ctl_.faults() > 0 || tainted_;
    tainted_ = ctl_.faults() > 0;
    if (faulty) {
      rls_.abort();
      ++faulty_;
      return ep;
    }
    if (!rls_.end(settings_)) {
      ++unexcited_;
      return ep;
    }
    const Model estimate = rls_.model();
    if (ctl_.update_model(estimate, tuning_, scratch_) == Status::ok)
      model_ = estimate;
    else
      ++rejected_;
    return ep;
  }

  // Controller::abort_batch; the estimator forgets the aborted samples too. Between batches there
  // is nothing to undo, for either.
  Status abort_batch() {
    if (status_ != Status::ok) return Status::not_ready;
    const bool open = ctl_.time() <= ctl_.batch().T;
    const Status s = ctl_.abort_batch();
    if (s == Status::ok && adapt_ && open) rls_.abort();
    return s;
  }

  Index faults() const { return ctl_.faults(); }
  Index relaxed() const { return ctl_.relaxed(); }
  Status applied(Scalar u) { return status_ == Status::ok ? ctl_.applied(u) : Status::not_ready; }
  Status batch_status() const { return ctl_.batch_status(); }  // Controller::batch_status
  Scalar level() const { return ctl_.level(); }
  Index time() const { return ctl_.time(); }
  const Batch<Scalar>& batch() const { return ctl_.batch(); }  // once setup() returned ok
  const Model& model() const { return model_; }                // the model of the current (next) batch
  const Rls<Scalar, n, m>& estimator() const { return rls_; }
  Index unexcited() const { return unexcited_; }  // batches not learnt from: no excitation
  Index faulty() const { return faulty_; }        // batches not learnt from: a lost measurement in it or the one before
  Index rejected() const { return rejected_; }    // estimates whose gains could not be formed

 private:
  void learn(bool measured, Scalar dy) {
    if (measured)
      rls_.sample(dy);
    else
      rls_.skip();
  }

  Ctl ctl_;
  Rls<Scalar, n, m> rls_;
  RlsSettings<Scalar> settings_{};
  Model model_{};
  TuningT tuning_{};
  Status status_ = Status::not_ready;
  typename Ctl::GainsT scratch_;          // the next gains, computed here before they replace the controller's
  bool adapt_ = false, tainted_ = false;  // tainted_: the last batch had a fault
  Scalar u_last_ = 0, up_last_ = 0;       // the last step's u(t,k) and u(t,k-1), as Controller keeps them
  Index unexcited_ = 0, rejected_ = 0, faulty_ = 0;
};

}  // namespace ipilc
