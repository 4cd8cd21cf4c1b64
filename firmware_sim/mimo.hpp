// firmware_sim's multivariable case (docs/mimo.md): the Wood-Berry column as the core runs it
// (ipilc::WoodBerryLoop, detail/wood_berry.hpp), every batch recorded.
#pragma once

#include <vector>

#include "ipilc.hpp"
#include "ipilc/detail/wood_berry.hpp"

namespace fwsim {

using ipilc::Index;

// One run of the named case: ipilc::WoodBerryLoop (the controller's first-order-per-row model,
// n = 1, m = 8, against the exact column, n = 2, m = 9, its batch memory inside), set up here, then
// ipilc::run. Records every batch (iterations x (T+1) x 2 values each).
template <class Scalar>
class WoodBerryRun {
 public:
  using Loop = ipilc::WoodBerryLoop<Scalar>;
  static constexpr int ny = Loop::ny, nu = Loop::nu, T = Loop::T;

  WoodBerryRun(Index iterations, const ipilc::Settings<Scalar>& settings)
      : K_(iterations),
        errors_(size_t(iterations)),
        faults_(size_t(iterations)),
        verdicts_(size_t(iterations)),
        ys_(size_t(iterations) * (T + 1) * ny),
        us_(size_t(iterations) * T * nu),
        rs_(size_t(iterations) * (T + 1) * ny) {
    status_ = loop_.setup(settings);
  }

  ipilc::Status status() const { return status_; }
  ipilc::Status run() {
    const ipilc::Record<Scalar> rec{errors_.data(), faults_.data(), ys_.data(), us_.data(), rs_.data(),      K_,
                                    nullptr,        nullptr,        nullptr,    nullptr,    verdicts_.data()};
    return loop_.run(K_, rec);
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
  Loop loop_;
  std::vector<Scalar> errors_;
  std::vector<Index> faults_;
  std::vector<ipilc::Status> verdicts_;
  std::vector<Scalar> ys_, us_, rs_;
  ipilc::Status status_ = ipilc::Status::not_ready;
};

}  // namespace fwsim
