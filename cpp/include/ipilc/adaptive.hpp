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

// Recursive least squares for the model's rows, on eq. (11) in increments, A dy(t) = B v(t):
// dy_j(t) = phi(t)' theta_j + e_j(t) for each output j, theta_j = row j of [A_1..A_n, B_1..B_m]
// (n ny + m nu values: A_i a full ny x ny block, as Carima allows), with the regressor
// phi(t) = [-dy(t-1), .., -dy(t-n), v(t-1), .., v(t-m)] (ny and nu values a sample, time-major;
// zero before t = 0: every batch from rest). SISO: theta = [a1..an, b1..bm].
//   K = P phi / (1 + phi' P phi),  theta_j += K (dy_j(t) - phi' theta_j),  P -= K phi' P.
// One P for all outputs: P's recursion reads phi alone, the same for every output, so ny MISO
// estimators started from the same P(0) and fed the same samples keep equal P_j; the shared P and
// theta (p x ny) are those ny estimators exactly, at the cost of one. A sample with an output lost
// would part them, and is learnt from by none: the controller counts it a fault for the whole
// sample (conventions §8) and Adaptive undoes that batch and the next (end_batch).
// A batch is staged: end() keeps it (then P /= forgetting) or, when it carried no information
// (sum of phi' P phi below min_information), undoes it. No heap after reset(); bounded work:
// a sample costs about 1.5 p^2 + (2 ny + 3) p multiply-adds (P phi, the triangle of P, theta), p = n ny + m nu.
template <class Scalar, int n = Dynamic, int m = Dynamic, int ny = 1, int nu = 1>
class Rls {
 public:
  static constexpr bool siso = ny == 1 && nu == 1;
  static constexpr int p = times(n, ny) == Dynamic || times(m, nu) == Dynamic ? Dynamic : n * ny + m * nu;
  using Vec = Eigen::Matrix<Scalar, p, 1>;
  using Theta = Eigen::Matrix<Scalar, p, ny>;  // column j: theta_j (SISO: Vec)
  using Mat = Eigen::Matrix<Scalar, p, p>;
  using Model = Carima<Scalar, n, m, ny, nu>;

  void reset(const Model& model, Scalar initial_covariance) {
    ny_ = model.outputs();
    nu_ = model.inputs();
    na_ = model.order_a() * ny_;
    const Index pp = na_ + model.order_b() * nu_;
    theta_.resize(pp, ny_);
    for (Index j = 0; j < ny_; ++j) {  // row j of A_i and B_l (SISO: theta = [a, b])
      for (Index i = 0; i < model.order_a(); ++i)
        for (Index c = 0; c < ny_; ++c) theta_(i * ny_ + c, j) = model.a(i * ny_ + j, c);
      for (Index l = 0; l < model.order_b(); ++l)
        for (Index c = 0; c < nu_; ++c) theta_(na_ + l * nu_ + c, j) = model.b(l * ny_ + j, c);
    }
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

  // The measured increments dy(t) (ny values): one equation per output, one shared update of P.
  void sample(const Scalar* dy) {
    if constexpr (siso) {
      sample(dy[0]);
    } else {
      Pphi_.noalias() = P_ * phi_;
      const Scalar q = phi_.dot(Pphi_);
      information_ += q;
      gain_ = Pphi_ / (Scalar(1) + q);
      for (Index j = 0; j < outs(); ++j) {
        const Scalar e = dy[j] - phi_.dot(theta_.col(j));  // the prediction error of output j
        theta_.col(j) += gain_ * e;
      }
      for (Index j = 0; j < P_.cols(); ++j)  // as sample(dy)
        for (Index i = 0; i <= j; ++i) P_(j, i) = P_(i, j) -= gain_[i] * Pphi_[j];
      push_dy(dy);
    }
  }
  void sample(Scalar dy) {
    static_assert(siso, "sample(dy) is SISO: sample(dy) with ny values");
    Pphi_.noalias() = P_ * phi_;
    const Scalar q = phi_.dot(Pphi_);
    information_ += q;
    gain_ = Pphi_ / (Scalar(1) + q);
    theta_ += gain_ * (dy - phi_.dot(theta_));
    // P -= K phi' P = gain Pphi': symmetric, so one triangle is computed and mirrored (exactly
    // symmetric whatever the rounding).
    for (Index j = 0; j < P_.cols(); ++j)
      for (Index i = 0; i <= j; ++i) P_(j, i) = P_(i, j) -= gain_[i] * Pphi_[j];
    auto past_dy = phi_.head(na_);
    push_front(past_dy, -dy);
  }

  // The applied v_i(t-1) in place of the one input() was given (an applied input reported after the step).
  void replace_input(Index i, Scalar v) { phi_[na_ + i] = v; }
  void replace_input(Scalar v) { replace_input(0, v); }

  // A sample with a lost measurement: no equation; dy(t) as the controller takes it (0 where lost)
  // in the history.
  void skip(const Scalar* dy) { push_dy(dy); }
  void skip() {
    static_assert(siso, "skip() is SISO: skip(dy) with ny values");
    auto past_dy = phi_.head(na_);
    push_front(past_dy, Scalar(0));
  }

  // The applied increments v(t) = u(t,k) - u(t,k-1) (nu values).
  void input(const Scalar* v) {
    auto past_v = phi_.tail(phi_.size() - na_);  // v(t-1), .., v(t-m)
    if constexpr (siso)
      push_front(past_v, v[0]);
    else
      push_front(past_v, v, ins());
  }
  void input(Scalar v) {
    static_assert(siso, "input(v) is SISO: input(v) with nu values");
    auto past_v = phi_.tail(phi_.size() - na_);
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

  // The estimate as a model: A_i and B_l rebuilt from the rows theta_j.
  Model model() const {
    if constexpr (siso) return Model{theta_.head(na_), theta_.tail(theta_.size() - na_)};
    Model out;
    const Index nn = na_ / ny_, mm = (theta_.rows() - na_) / nu_;
    out.a.resize(nn * ny_, ny_);
    out.b.resize(mm * ny_, nu_);
    for (Index j = 0; j < ny_; ++j) {
      for (Index i = 0; i < nn; ++i)
        for (Index c = 0; c < ny_; ++c) out.a(i * ny_ + j, c) = theta_(i * ny_ + c, j);
      for (Index l = 0; l < mm; ++l)
        for (Index c = 0; c < nu_; ++c) out.b(l * ny_ + j, c) = theta_(na_ + l * nu_ + c, j);
    }
    return out;
  }
  const Theta& theta() const { return theta_; }
  const Mat& covariance() const { return P_; }  // the one P of every output (see above)

 private:
  void push_dy(const Scalar* dy) {  // -dy(t-1), .., -dy(t-n), ny values each
    auto past_dy = phi_.head(na_);
    if constexpr (siso) {
      push_front(past_dy, -dy[0]);
    } else {
      shift(past_dy, outs());
      for (Index j = 0; j < outs() && j < na_; ++j) past_dy[j] = -dy[j];
    }
  }
  // The outputs and inputs, known at compile time unless Dynamic.
  Index outs() const { return ny != Dynamic ? Index(ny) : ny_; }
  Index ins() const { return nu != Dynamic ? Index(nu) : nu_; }

  Index na_ = 0, ny_ = ny == Dynamic ? 1 : ny, nu_ = nu == Dynamic ? 1 : nu;  // na_: n ny
  Theta theta_, saved_theta_;
  Vec phi_, Pphi_, gain_;  // Pphi_, gain_: scratch of sample()
  Mat P_, saved_P_;
  Scalar information_ = 0;
};

// The controller with its model estimated between batches: the same interface as Controller
// (setup, begin_batch, step, applied, end_batch, abort_batch), plus the model in use and three
// counts. Given no RlsSettings it adapts nothing and is the Controller, to the bit. ny, nu: as
// Controller (docs/mimo.md); the estimator is Rls<Scalar, n, m, ny, nu>, every row of the model
// learnt, and the gains recomputed between batches by Controller::update_model (eqs. 18-22).
template <class Scalar, int n = Dynamic, int m = Dynamic, int N = Dynamic, int M = Dynamic,
          template <class, int, int, int, int, int, int> class Limiter = NoLimiter, int ny = 1, int nu = 1>
class Adaptive {
 public:
  using Ctl = Controller<Scalar, n, m, N, M, Limiter, ny, nu>;
  using Model = Carima<Scalar, n, m, ny, nu>;
  using TuningT = Tuning<Scalar, N, M, ny, nu>;
  using Estimator = Rls<Scalar, n, m, ny, nu>;
  using Sz = typename Ctl::Sz;
  static constexpr bool siso = ny == 1 && nu == 1;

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
    y_prev_.setZero(model.outputs());  // (fixed sizes: no heap)
    dy_.setZero(model.outputs());
    u_prev_.setZero(model.inputs());
    v_.setZero(model.inputs());
    u_last_.setZero(model.inputs());
    up_last_.setZero(model.inputs());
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

  // y: the ny outputs y(t,k); writes the nu inputs u(t,k) (Controller::step), and learns from the
  // sample: eq. (11)'s increments dy(t) and v(t).
  void step(const Scalar* y, Scalar* u) {
    if constexpr (siso) {
      u[0] = step(y[0]);
      return;
    }
    const Index p = outs(), q = ins();
    if (status_ != Status::ok) {  // a failed setup: not even the previous one acts
      for (Index i = 0; i < q; ++i) u[i] = Scalar(0);
      return;
    }
    if (!adapt_ || ctl_.time() >= ctl_.batch().T) return ctl_.step(y, u);
    const Index t = ctl_.time();
    const Batch<Scalar>& b = ctl_.batch();
    for (Index i = 0; t > 0 && i < q; ++i) {
      const Scalar applied = b.u[(t - 1) * q + i];
      if (applied != u_last_[i] && std::isfinite(applied))  // an applied input reported (a non-finite
        rls_.replace_input(i, applied - up_last_[i]);       // one: the step's fault)
    }
    for (Index j = 0; j < p; ++j) y_prev_[j] = b.y[t * p + j];
    for (Index i = 0; i < q; ++i) u_prev_[i] = b.u[t * q + i];
    ctl_.step(y, u);
    learn(t, y);
    for (Index i = 0; i < q; ++i) {
      v_[i] = u[i] - u_prev_[i];
      u_last_[i] = u[i];
      up_last_[i] = u_prev_[i];
    }
    rls_.input(v_.data());
  }
  Scalar step(Scalar y) {
    static_assert(siso, "step(y) is SISO: step(y, u) reads ny outputs and writes nu inputs");
    // The same as step(y, u) at ny = nu = 1, its values in registers.
    if (status_ != Status::ok) return Scalar(0);
    if (!adapt_ || ctl_.time() >= ctl_.batch().T) return ctl_.step(y);
    const Index t = ctl_.time();
    const Batch<Scalar>& b = ctl_.batch();
    if (t > 0 && b.u[t - 1] != u_last_[0] && std::isfinite(b.u[t - 1])) rls_.replace_input(b.u[t - 1] - up_last_[0]);
    const Scalar y_prev = b.y[t], u_prev = b.u[t];
    const Scalar u = ctl_.step(y);
    learn(b.y[t] == y, y - y_prev);
    rls_.input(u - u_prev);
    u_last_[0] = u;
    up_last_[0] = u_prev;
    return u;
  }

  // E_p of the batch, as Controller::end_batch; then the estimate: kept or undone, and used for the
  // next batch's gains unless they cannot be formed.
  Scalar end_batch(const Scalar* y) {
    if (status_ != Status::ok) return std::numeric_limits<Scalar>::quiet_NaN();
    if (!adapt_ || ctl_.time() != ctl_.batch().T) return ctl_.end_batch(y);
    const Index T = ctl_.batch().T, p = outs();
    Scalar ep;
    if constexpr (siso) {  // (as step(y))
      const Scalar y_prev = ctl_.batch().y[T];
      ep = ctl_.end_batch(y);
      learn(ctl_.batch().y[T] == y[0], y[0] - y_prev);
    } else {
      for (Index j = 0; j < p; ++j) y_prev_[j] = ctl_.batch().y[T * p + j];
      ep = ctl_.end_batch(y);
      learn(T, y);
    }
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
  Scalar end_batch(Scalar y) {
    static_assert(siso, "end_batch(y) is SISO: end_batch(y) with ny values");
    return end_batch(&y);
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
  Index predicted() const { return ctl_.predicted(); }
  Index measured() const { return ctl_.measured(); }
  Status applied(const Scalar* u) { return status_ == Status::ok ? ctl_.applied(u) : Status::not_ready; }
  Status applied(Scalar u) {
    static_assert(siso, "applied(u) is SISO: applied(u) with nu values");
    return applied(&u);
  }
  Status batch_status() const { return ctl_.batch_status(); }  // Controller::batch_status
  Scalar level() const { return ctl_.level(); }
  Index time() const { return ctl_.time(); }
  Index outputs() const { return ctl_.outputs(); }
  Index inputs() const { return ctl_.inputs(); }
  const Batch<Scalar>& batch() const { return ctl_.batch(); }  // once setup() returned ok
  const Ctl& controller() const { return ctl_; }
  const Model& model() const { return model_; }  // the model of the current (next) batch
  const Estimator& estimator() const { return rls_; }
  Index unexcited() const { return unexcited_; }  // batches not learnt from: no excitation
  Index faulty() const { return faulty_; }        // batches not learnt from: a lost measurement in it or the one before
  Index rejected() const { return rejected_; }    // estimates whose gains could not be formed

 private:
  // After the step (or end_batch) at t: dy(t) as the controller recorded it, y(t,k) - y(t,k-1), 0
  // where it lost the measurement (it keeps exactly y unless it lost it); one equation per output
  // if every output was measured, else none (conventions §8).
  void learn(Index t, const Scalar* y) {
    const Index p = outs();
    const Scalar* kept = ctl_.batch().y.data() + t * p;
    bool measured = true;
    for (Index j = 0; j < p; ++j) {
      const bool own = kept[j] == y[j];
      measured = measured && own;
      dy_[j] = own ? y[j] - y_prev_[j] : Scalar(0);
    }
    if (measured)
      rls_.sample(dy_.data());
    else
      rls_.skip(dy_.data());
  }

  // SISO: the measured dy(t) is one equation; a lost one, none (dy = 0 in the history).
  void learn(bool measured, Scalar dy) {
    if (measured)
      rls_.sample(dy);
    else
      rls_.skip();
  }

  // The outputs and inputs, known at compile time unless Dynamic.
  Index outs() const { return ny != Dynamic ? Index(ny) : ctl_.outputs(); }
  Index ins() const { return nu != Dynamic ? Index(nu) : ctl_.inputs(); }

  Ctl ctl_;
  Estimator rls_;
  RlsSettings<Scalar> settings_{};
  Model model_{};
  TuningT tuning_{};
  Status status_ = Status::not_ready;
  typename Ctl::GainsT scratch_;          // the next gains, computed here before they replace the controller's
  bool adapt_ = false, tainted_ = false;  // tainted_: the last batch had a fault
  // One sample's y(t,k-1) and dy(t), u(t,k-1) and v(t); the last step's u(t,k) and u(t,k-1), as
  // Controller keeps them (an applied input differs). Sized at setup (fixed sizes: in place).
  typename Sz::VecY y_prev_{}, dy_{};
  typename Sz::VecU u_prev_{}, v_{}, u_last_{}, up_last_{};
  Index unexcited_ = 0, rejected_ = 0, faulty_ = 0;
};

}  // namespace ipilc
