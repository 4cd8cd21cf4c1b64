// Output limits (Constraints::y_min, y_max; conventions §10): on a heater whose unconstrained
// learning overshoots its points, the limit holds on the model at every sample, in double and float,
// at fixed sizes (QpOutputLimiter: no heap in the step) as at dynamic ones; limits that never bind
// change nothing, bit for bit; a fixed-size QpLimiter refuses them (Status::output_room); the
// Wood-Berry model as its own plant keeps a limit on one output.
#include "no_malloc.hpp"  // first: before Eigen

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "check.hpp"
#include "ipilc.hpp"
#include "ipilc/detail/wood_berry.hpp"

using ipilc::Index;
constexpr int D = ipilc::Dynamic;

// The heater: two lags (a double pole at 0.8), y to 1.0 at t = 8 and held to t = 40; N = 5, M = 3,
// Q = I, S = 0.01 I. The unconstrained learning overshoots to 1.0245 between the points.
constexpr int T = 40, N = 5, M = 3;
constexpr double limit = 1.01;

struct HeaterRun {
  std::vector<double> peak, errors, u;  // per batch: the largest y(t), E_p; every batch's inputs
  Index predicted = 0, measured = 0, faults = 0;
};

template <class Ctl, class Scalar = double>
HeaterRun heater(Index K, const ipilc::Constraints<Scalar>* c = nullptr, bool no_malloc = false) {
  using Model = typename Ctl::Model;
  Model model;
  model.a.resize(2);
  model.b.resize(1);
  model.a << Scalar(-1.6), Scalar(0.64);
  model.b << Scalar(0.04);
  static int times[2] = {8, 40};
  static Scalar values[2] = {1, 1};
  const ipilc::Task<Scalar> task{times, values, 2, T};
  typename Ctl::TuningT tuning{Ctl::TuningT::Sz::MatQ::Identity(N, N),
                               Scalar(0.01) * Ctl::TuningT::Sz::MatS::Identity(M, M)};
  static std::vector<Scalar> y(T + 1), u(T), r(T + 1);
  ipilc::Batch<Scalar> batch(y.data(), u.data(), r.data(), T);
  ipilc::initial_reference(ipilc::InitialReference::smooth, task, batch.r);
  static Ctl ctl;
  CHECK(ctl.setup(model, tuning, task, batch, {}, c) == ipilc::Status::ok);
  ipilc::CarimaPlant<Scalar, 2, 1> plant(ipilc::Carima<Scalar, 2, 1>{model.a, model.b});
  HeaterRun out;
  const int failures = eigen_assert_failures;
  for (Index k = 0; k < K; ++k) {
    ctl.begin_batch();
    plant.reset();
    double peak = -1e300;
    for (Index t = 0; t < T; ++t) {
      const Scalar yt = plant.output(0);
      peak = std::max(peak, double(yt));
      if (no_malloc) Eigen::internal::set_is_malloc_allowed(false);
      const Scalar ut = ctl.step(yt);
      if (no_malloc) Eigen::internal::set_is_malloc_allowed(true);
      plant.input(ut);
    }
    const Scalar yT = plant.output(0);
    out.peak.push_back(std::max(peak, double(yT)));
    out.errors.push_back(double(ctl.end_batch(yT)));
    out.predicted += ctl.predicted();
    out.measured += ctl.measured();
    out.faults += ctl.faults();
    out.u.insert(out.u.end(), u.begin(), u.end());
  }
  CHECK(eigen_assert_failures == failures);
  return out;
}

void the_limit_holds_on_the_model() {
  double ymax = limit;
  ipilc::Constraints<double> c;
  c.y_max = {&ymax, 1};
  using Dyn = ipilc::Controller<double, D, D, D, D, ipilc::QpLimiter>;
  using Fixed = ipilc::Controller<double, 2, 1, N, M, ipilc::QpOutputLimiter>;
  const HeaterRun free = heater<ipilc::Controller<double, D, D, D, D>>(30);
  CHECK(free.peak.back() > 1.02);  // the overshoot the limit is for
  const HeaterRun dyn = heater<Dyn>(30, &c), fixed = heater<Fixed>(30, &c, true);
  const double tol = 1024 * std::numeric_limits<double>::epsilon() * 2 * limit;
  for (const HeaterRun* run : {&dyn, &fixed}) {
    CHECK(*std::max_element(run->peak.begin(), run->peak.end()) <= limit + tol);
    CHECK(run->predicted == 0 && run->measured == 0 && run->faults == 0);
    CHECK(run->errors.back() < 1e-3 * run->errors.front());
  }
  double worst = 0;
  for (size_t i = 0; i < dyn.u.size(); ++i) worst = std::max(worst, std::fabs(dyn.u[i] - fixed.u[i]));
  CHECK(worst <= 1e-12);  // fixed sizes: the same QPs, other loop bounds
}

void in_float() {
  float ymax = float(limit);
  ipilc::Constraints<float> c;
  c.y_max = {&ymax, 1};
  const HeaterRun run = heater<ipilc::Controller<float, 2, 1, N, M, ipilc::QpOutputLimiter>, float>(30, &c, true);
  const double tol = 1024 * double(std::numeric_limits<float>::epsilon()) * 2 * limit;
  CHECK(*std::max_element(run.peak.begin(), run.peak.end()) <= limit + tol);
  CHECK(run.measured == 0 && run.faults == 0);
}

void limits_that_never_bind_change_nothing() {
  double lo = -1e6, hi = 1e6;
  ipilc::Constraints<double> c;
  c.y_min = {&lo, 1};
  c.y_max = {&hi, 1};
  const HeaterRun free = heater<ipilc::Controller<double, D, D, D, D>>(15);
  const HeaterRun loose = heater<ipilc::Controller<double, D, D, D, D, ipilc::QpLimiter>>(15, &c);
  CHECK(free.u == loose.u && free.errors == loose.errors);
}

void a_fixed_qp_limiter_has_no_room() {
  double ymax = limit;
  ipilc::Constraints<double> c;
  c.y_max = {&ymax, 1};
  ipilc::Carima<double, 2, 1> model{(Eigen::Vector2d() << -1.6, 0.64).finished(), Eigen::Matrix<double, 1, 1>(0.04)};
  int times[1] = {8};
  double values[1] = {1};
  std::vector<double> y(T + 1), u(T), r(T + 1);
  ipilc::Batch<double> batch(y.data(), u.data(), r.data(), T);
  static ipilc::Controller<double, 2, 1, N, M, ipilc::QpLimiter> ctl;
  const ipilc::Tuning<double, N, M> tuning{Eigen::Matrix<double, N, N>::Identity(),
                                           0.01 * Eigen::Matrix<double, M, M>::Identity()};
  CHECK(ctl.setup(model, tuning, {times, values, 1, T}, batch, {}, &c) == ipilc::Status::output_room);
  double crossed[2] = {1.0, 0.5};
  c.y_min = {&crossed[0], 1};
  c.y_max = {&crossed[1], 1};
  CHECK(c.check(T) == ipilc::Status::output_bounds);
  c.y_max = {crossed, 3};  // neither 1, ny nor T ny values
  CHECK(c.check(T) == ipilc::Status::bound_length);
}

void wood_berry_keeps_a_limit_on_one_output() {
  using WB = ipilc::WoodBerry;
  constexpr int TW = WB::T;
  const auto model = ipilc::wood_berry_first_order<double>();
  double values[WB::s];
  const auto task = ipilc::wood_berry_task<double>(values);
  const ipilc::Tuning<double, D, D, D, D> tuning{WB::Q * Eigen::MatrixXd::Identity(WB::N * 2, WB::N * 2),
                                                 WB::S * Eigen::MatrixXd::Identity(WB::M * 2, WB::M * 2)};
  std::vector<double> y(2 * (TW + 1)), u(2 * TW), r(2 * (TW + 1));
  ipilc::Batch<double> batch(y.data(), u.data(), r.data(), TW, ipilc::Channels{2, 2});
  ipilc::initial_reference(ipilc::InitialReference::smooth, task, batch.r);
  double ymax[2] = {1.02, std::numeric_limits<double>::infinity()};  // y1 only, one value per output
  ipilc::Constraints<double> c;
  c.y_max = {ymax, 2};
  static ipilc::Controller<double, D, D, D, D, ipilc::QpLimiter, D, D> ctl;
  CHECK(ctl.setup(model, tuning, task, batch, {}, &c) == ipilc::Status::ok);
  ipilc::CarimaPlant<double, D, D, D, D> plant(model);  // the model as its own plant
  double yt[2], ut[2], peak = -1e300, e0 = 0, e = 0;
  Index measured = 0;
  for (Index k = 0; k < 20; ++k) {
    ctl.begin_batch();
    plant.reset();
    for (Index t = 0; t < TW; ++t) {
      plant.output(nullptr, yt);
      peak = std::max(peak, yt[0]);
      ctl.step(yt, ut);
      plant.input(ut);
    }
    plant.output(nullptr, yt);
    peak = std::max(peak, yt[0]);
    e = ctl.end_batch(yt);
    if (k == 0) e0 = e;
    measured += ctl.measured();
  }
  CHECK(peak <= 1.02 + 1e-12 && measured == 0);
  CHECK(e < 1e-2 * e0);
}

int main() {
  the_limit_holds_on_the_model();
  in_float();
  limits_that_never_bind_change_nothing();
  a_fixed_qp_limiter_has_no_room();
  wood_berry_keeps_a_limit_on_one_output();
  return report("test_output_limits");
}
