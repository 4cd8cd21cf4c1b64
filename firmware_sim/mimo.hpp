// firmware_sim's multivariable case (docs/mimo.md): the Wood-Berry column as the core runs it
// (ipilc::WoodBerryLoop's model, tuning and plant, detail/wood_berry.hpp), every batch recorded;
// optionally with the plant's channel gains scaled, the model adapted (ipilc::Adaptive) and input
// bounds per input (ipilc::QpLimiter) and output limits per output (ipilc::QpOutputLimiter).
#pragma once

#include <vector>

#include "ipilc.hpp"
#include "ipilc/detail/wood_berry.hpp"

namespace fwsim {

using ipilc::Index;

// What the named case may change: the simulated column's gains, and adaptation.
struct WoodBerrySpec {
  Index iterations = 30;
  double plant_gain[2][2] = {{1.0, 1.0}, {1.0, 1.0}};  // channel (j, i)'s gain K_ji times this, in the plant only
  bool adapt = false;                                  // RLS between batches (ipilc::Adaptive)
  double forgetting = ipilc::Defaults::forgetting;
  double initial_covariance = ipilc::Defaults::initial_covariance;
  // Input bounds and output limits (conventions §10), bound kind (u_min, u_max, du_max, v_max, then
  // y_min, y_max) then input (output): given[k] says whether kind k is; the values of every sample.
  bool given[6] = {false, false, false, false, false, false};
  double bound[6][2] = {};
  bool outputs() const { return given[4] || given[5]; }
  bool bounded() const { return given[0] || given[1] || given[2] || given[3] || outputs(); }
};

// One run of the named case: ipilc::WoodBerryLoop's controller model (first order per row, n = 1,
// m = 8) and tuning against the exact column (n = 2, m = 9) with its gains scaled by plant_gain,
// through ipilc::Adaptive at the same fixed sizes (without adaptation, the Controller to the bit:
// the plain named case, ipilc::WoodBerryLoop::run's numbers). Records every batch (iterations x
// (T+1) x 2 values each) and the model every batch used. Allocates at construction only. Limiter:
// ipilc::QpOutputLimiter for output limits (QpLimiter at these fixed sizes has no room for them).
template <class Scalar, template <class, int, int, int, int, int, int> class Limiter = ipilc::QpLimiter>
class WoodBerryRun {
 public:
  using Loop = ipilc::WoodBerryLoop<Scalar>;
  using WB = ipilc::WoodBerry;
  static constexpr int ny = Loop::ny, nu = Loop::nu, T = Loop::T;
  // (without bounds the unconstrained step, bit for bit)
  using Ctl = ipilc::Adaptive<Scalar, WB::n1, WB::m1, WB::N, WB::M, Limiter, ny, nu>;
  using Model = typename Ctl::Model;
  static constexpr Index model_size = (WB::n1 * ny + WB::m1 * nu) * ny;  // the stacked a, then b

  // It views its own members (batch memory, targets): a copy would point into the original.
  WoodBerryRun(const WoodBerryRun&) = delete;
  WoodBerryRun& operator=(const WoodBerryRun&) = delete;

  WoodBerryRun(const WoodBerrySpec& spec, const ipilc::Settings<Scalar>& settings)
      : K_(spec.iterations),
        errors_(size_t(K_)),
        faults_(size_t(K_)),
        relaxed_(size_t(K_)),
        predicted_(size_t(K_)),
        measured_(size_t(K_)),
        verdicts_(size_t(K_)),
        ys_(size_t(K_) * (T + 1) * ny),
        us_(size_t(K_) * T * nu),
        rs_(size_t(K_) * (T + 1) * ny),
        models_(spec.adapt ? size_t(K_) * model_size : 0),
        y_((T + 1) * ny),
        u_(T * nu),
        r_((T + 1) * ny),
        plant_(ipilc::wood_berry_model<Scalar, WB::n, WB::m, ny, nu>(spec.plant_gain)) {
    const ipilc::RlsSettings<Scalar> rls{Scalar(spec.forgetting), Scalar(spec.initial_covariance),
                                         Scalar(ipilc::Defaults::min_information)};
    ipilc::Batch<Scalar> batch(y_.data(), u_.data(), r_.data(), T, ipilc::Channels{ny, nu});
    const ipilc::Task<Scalar> task = ipilc::wood_berry_task<Scalar>(values_);  // viewed by the controller
    ipilc::initial_reference(ipilc::InitialReference::smooth, task, batch.r);  // as WoodBerryLoop::setup
    ipilc::Bound<Scalar>* kinds[6] = {&limits_.u_min, &limits_.u_max, &limits_.du_max,
                                      &limits_.v_max, &limits_.y_min, &limits_.y_max};
    for (int k = 0; k < 6; ++k)
      if (spec.given[k]) {
        for (int i = 0; i < 2; ++i) bounds_[k][i] = ipilc::bound_in<Scalar>(spec.bound[k][i], k);
        *kinds[k] = ipilc::Bound<Scalar>{bounds_[k], 2};
      }
    status_ = ctl_.setup(Loop::model(), Loop::tuning(), task, batch, settings, spec.bounded() ? &limits_ : nullptr,
                         spec.adapt ? &rls : nullptr);
  }

  ipilc::Status status() const { return status_; }
  ipilc::Status run() {
    ipilc::Record<Scalar> rec{errors_.data(), faults_.data(), ys_.data(), us_.data(),      rs_.data(),      K_,
                              nullptr,        nullptr,        nullptr,    relaxed_.data(), verdicts_.data()};
    rec.predicted = predicted_.data();
    rec.measured = measured_.data();
    Scalar* models = models_.empty() ? nullptr : models_.data();
    return ipilc::run(ctl_, plant_, K_, rec, {}, [models](Index k, const Ctl& c) {
      if (!models) return;
      Scalar* out = models + k * model_size;
      for (Index i = 0; i < c.model().a.size(); ++i) *out++ = c.model().a.data()[i];
      for (Index i = 0; i < c.model().b.size(); ++i) *out++ = c.model().b.data()[i];
    });
  }
  Index iterations() const { return K_; }
  const std::vector<Scalar>& errors() const { return errors_; }
  const std::vector<Index>& faults() const { return faults_; }
  const std::vector<Index>& relaxed() const { return relaxed_; }  // samples whose bounds were relaxed
  // Samples whose output limits could not hold on the prediction, outputs measured past them.
  const std::vector<Index>& predicted() const { return predicted_; }
  const std::vector<Index>& measured() const { return measured_; }
  const std::vector<ipilc::Status>& verdicts() const { return verdicts_; }
  const std::vector<Scalar>& y() const { return ys_; }  // batch k-1: [(k-1) (T+1) ny ..), time-major
  const std::vector<Scalar>& u() const { return us_; }
  const std::vector<Scalar>& r() const { return rs_; }
  // With adaptation, row k-1: the model batch k used, its stacked a then b, each column-major.
  const std::vector<Scalar>& models() const { return models_; }
  const Ctl& controller() const { return ctl_; }  // model(): the next batch's; unexcited(), faulty(), rejected()

 private:
  Index K_;
  std::vector<Scalar> errors_;
  std::vector<Index> faults_, relaxed_, predicted_, measured_;
  std::vector<ipilc::Status> verdicts_;
  std::vector<Scalar> ys_, us_, rs_, models_;
  std::vector<Scalar> y_, u_, r_;  // the batch memory
  Scalar values_[WB::s] = {};
  Scalar bounds_[6][2] = {};  // per input (output): viewed by limits_, which the controller views
  static_assert(ny == 2 && nu == 2, "bounds_ holds two values of each kind");
  ipilc::Constraints<Scalar> limits_{};
  Ctl ctl_;
  typename Loop::Plant plant_;
  ipilc::Status status_ = ipilc::Status::not_ready;
};

}  // namespace fwsim
