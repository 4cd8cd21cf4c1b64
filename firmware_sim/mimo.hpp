// firmware_sim's multivariable case (docs/mimo.md): the Wood-Berry column (detail/wood_berry.hpp),
// its controller at fixed sizes, the exact column as the plant, run by ipilc::run.
#pragma once

#include <cstdio>
#include <vector>

#include "ipilc.hpp"
#include "ipilc/detail/wood_berry.hpp"

namespace fwsim {

using ipilc::Index;

// One run of the named case: the controller's first-order-per-row model (n = 1, m = 8) against the
// exact column written over one denominator per row (n = 2, m = 9); storage allocated here, then
// ipilc::run. Records every batch (iterations x (T+1) x 2 values each).
template <class Scalar>
class WoodBerryRun {
 public:
  using WB = ipilc::WoodBerry;
  static constexpr int ny = 2, nu = 2, T = WB::T;
  using Ctl = ipilc::Controller<Scalar, WB::n1, WB::m1, WB::N, WB::M, ipilc::NoLimiter, ny, nu>;
  using Plant = ipilc::CarimaPlant<Scalar, WB::n, WB::m, ny, nu>;

  WoodBerryRun(Index iterations, const ipilc::Settings<Scalar>& settings)
      : K_(iterations),
        plant_(ipilc::wood_berry_model<Scalar, WB::n, WB::m, ny, nu>()),
        y_((T + 1) * ny),
        u_(T * nu),
        r_((T + 1) * ny),
        errors_(size_t(iterations)),
        faults_(size_t(iterations)),
        verdicts_(size_t(iterations)),
        ys_(size_t(iterations) * (T + 1) * ny),
        us_(size_t(iterations) * T * nu),
        rs_(size_t(iterations) * (T + 1) * ny) {
    const auto task = ipilc::wood_berry_task<Scalar>(values_);
    typename Ctl::TuningT tuning;
    tuning.Q = Scalar(WB::Q) * Ctl::TuningT::Sz::MatQ::Identity();
    tuning.S = Scalar(WB::S) * Ctl::TuningT::Sz::MatS::Identity();
    ipilc::Batch<Scalar> batch(y_.data(), u_.data(), r_.data(), T, ipilc::Channels{ny, nu});
    ipilc::initial_reference(ipilc::InitialReference::smooth, task, batch.r);
    status_ =
        ctl_.setup(ipilc::wood_berry_first_order<Scalar, WB::n1, WB::m1, ny, nu>(), tuning, task, batch, settings);
  }

  ipilc::Status status() const { return status_; }
  ipilc::Status run() {
    const ipilc::Record<Scalar> rec{errors_.data(), faults_.data(), ys_.data(), us_.data(), rs_.data(),      K_,
                                    nullptr,        nullptr,        nullptr,    nullptr,    verdicts_.data()};
    return ipilc::run(ctl_, plant_, K_, rec);
  }
  Index iterations() const { return K_; }
  const std::vector<Scalar>& errors() const { return errors_; }
  const std::vector<Index>& faults() const { return faults_; }
  const std::vector<ipilc::Status>& verdicts() const { return verdicts_; }
  const std::vector<Scalar>& y() const { return ys_; }  // batch k-1: [(k-1) (T+1) ny ..), time-major
  const std::vector<Scalar>& u() const { return us_; }
  const std::vector<Scalar>& r() const { return rs_; }

 private:
  Index K_;
  Ctl ctl_;
  Plant plant_;
  Scalar values_[WB::s];
  std::vector<Scalar> y_, u_, r_, errors_;
  std::vector<Index> faults_;
  std::vector<ipilc::Status> verdicts_;
  std::vector<Scalar> ys_, us_, rs_;
  ipilc::Status status_ = ipilc::Status::not_ready;
};

}  // namespace fwsim
