// Debug only: the step, the batch change, the in-place reference update and the fault path
// allocate nothing, for the dynamic-size and the fixed-size instantiation (EIGEN_RUNTIME_NO_MALLOC).
#include "no_malloc.hpp"  // first: before Eigen

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "check.hpp"
#include "ipilc.hpp"
#include "ipilc/detail/paper_cases.hpp"

using ipilc::Index;

template <int n, int m, int N, int M>
void run_without_malloc(const ipilc::PaperCase& pc) {
  const auto model = ipilc::model_of<double, n, m>(pc);
  const Index T = pc.T, K = 4;
  double values[4];
  const ipilc::Task<double> task = ipilc::task_of(pc, values);
  std::vector<double> y(T + 1), u(T), r(T + 1), errors(K), yk(T + 1), uk(T), rk(T + 1);
  std::vector<Index> faults(K);
  ipilc::Batch<double> batch(y.data(), u.data(), r.data(), T);
  ipilc::initial_reference(ipilc::InitialReference::smooth, task, batch.r);
  ipilc::Controller<double, n, m, N, M> ctl;
  CHECK(ctl.setup(model, ipilc::tuning_of<double, N, M>(pc), task, batch,
                  ipilc::Settings<double>{ipilc::ReferenceMode::updating, pc.lambda0}) == ipilc::Status::ok);
  ipilc::CarimaPlant<double, n, m> plant(model);
  const ipilc::Record<double> rec{errors.data(), faults.data(), yk.data(), uk.data(), rk.data(), 1};

  Eigen::internal::set_is_malloc_allowed(false);
  ipilc::run(ctl, plant, K, rec);  // several batches, UR in place
  // The fault path: non-finite measurements at a critical and an ordinary sample.
  ctl.begin_batch();
  plant.reset();
  for (Index t = 0; t < T; ++t) {
    double yt = plant.output(0.0);
    if (t == pc.times[0]) yt = std::numeric_limits<double>::quiet_NaN();
    if (t == 5) yt = std::numeric_limits<double>::infinity();
    const double ut = ctl.step(yt);
    CHECK(std::isfinite(ut));
    plant.input(ut);
  }
  const double ep = ctl.end_batch(plant.output(0.0));
  Eigen::internal::set_is_malloc_allowed(true);

  CHECK(ctl.faults() == 2);
  CHECK(std::isnan(ep));  // a critical output was not measured
  CHECK(errors[K - 1] < errors[0]);
}

// The constrained step (QpLimiter): bounds that bind, a relaxed start, the fallback of a lost
// measurement, an applied input written into the memory and a simulated actuator, without a single
// allocation; every input inside its bounds. Also the float instantiation.
template <class Scalar, int n, int m, int N, int M>
void bounded_without_malloc(const ipilc::PaperCase& pc) {
  const auto model = ipilc::model_of<Scalar, n, m>(pc);
  const Index T = pc.T, K = 4;
  Scalar values[4];
  const ipilc::Task<Scalar> task = ipilc::task_of(pc, values);
  std::vector<Scalar> y(T + 1), u(T), r(T + 1), errors(K), yk(T + 1), uk(T), rk(T + 1), up(T);
  std::vector<Index> faults(K), relaxed(K);
  std::vector<Scalar> umax(T);                           // per sample
  const Scalar limit = Scalar(pc.a[0] > 0 ? 25 : 0.76);  // 90 % (unstable) and 60 % (stable) of the peak |u|
  for (Index t = 0; t < T; ++t) umax[t] = limit * Scalar(1 + 0.1 * std::sin(double(t)));
  const Scalar umin = -limit, du = limit / 4, vmax = limit / 8;
  const ipilc::Constraints<Scalar> c{{&umin, 1}, {umax.data(), T}, {&du, 1}, {&vmax, 1}};
  ipilc::Batch<Scalar> batch(y.data(), u.data(), r.data(), T);
  ipilc::initial_reference(ipilc::InitialReference::smooth, task, batch.r);
  std::fill(u.begin(), u.end(), Scalar(2) * limit);  // a start far outside: relaxed at first
  ipilc::Controller<Scalar, n, m, N, M, ipilc::QpLimiter> ctl;
  CHECK(ctl.setup(model, ipilc::tuning_of<Scalar, N, M>(pc), task, batch,
                  ipilc::Settings<Scalar>{ipilc::ReferenceMode::updating, Scalar(pc.lambda0), ipilc::Start::memory},
                  &c) == ipilc::Status::ok);
  ipilc::CarimaPlant<Scalar, n, m> plant(model);
  const ipilc::Actuator<Scalar> actuator{-limit / 2, limit / 2, du, true};
  const ipilc::Record<Scalar> rec{errors.data(), faults.data(), yk.data(), uk.data(),     rk.data(), 1,
                                  nullptr,       nullptr,       up.data(), relaxed.data()};
  const ipilc::Record<Scalar> plain{errors.data(), faults.data(), yk.data(), uk.data(),     rk.data(), 1,
                                    nullptr,       nullptr,       nullptr,   relaxed.data()};

  Eigen::internal::set_is_malloc_allowed(false);
  ipilc::run(ctl, plant, K, plain);
  const Index relaxed_first = relaxed[0];
  ctl.begin_batch();  // a lost measurement, and an applied input written into the memory
  plant.reset();
  Scalar last = 0;
  bool inside = true;
  for (Index t = 0; t < T; ++t) {
    const Scalar yt = t == 7 ? std::numeric_limits<Scalar>::quiet_NaN() : plant.output(Scalar(0));
    const Scalar ut = ctl.step(yt);
    const Scalar tol = Scalar(8) * std::numeric_limits<Scalar>::epsilon() * limit;
    inside = inside && ut >= umin && ut <= umax[t] && std::fabs(ut - last) <= du + tol;
    if (t == 7) CHECK(ctl.faults() == 1);
    const Scalar applied = ut > limit / 2 ? limit / 2 : ut;
    batch.u[t] = applied;  // the caller's memory: what the actuator did
    last = applied;
    plant.input(applied);
  }
  ctl.end_batch(plant.output(Scalar(0)));
  ipilc::RunOptions<Scalar> options;
  options.actuator = &actuator;
  ipilc::run(ctl, plant, K, rec, options);
  Eigen::internal::set_is_malloc_allowed(true);

  CHECK(inside);
  CHECK(relaxed_first > 0);
  for (Index t = 0; t < T; ++t) CHECK(std::fabs(up[t]) <= limit / 2 && std::fabs(u[t]) <= limit / 2);
}

int main() {
  // The guard is live: an allocation under it is caught.
  Eigen::internal::set_is_malloc_allowed(false);
  {
    Eigen::VectorXd probe(16);
    (void)probe;
  }
  Eigen::internal::set_is_malloc_allowed(true);
  CHECK(eigen_assert_failures == 1);
  eigen_assert_failures = 0;

  for (const ipilc::PaperCase& pc : ipilc::paper_cases) {
    run_without_malloc<ipilc::Dynamic, ipilc::Dynamic, ipilc::Dynamic, ipilc::Dynamic>(pc);
    run_without_malloc<2, 2, 4, 3>(pc);
    bounded_without_malloc<double, ipilc::Dynamic, ipilc::Dynamic, ipilc::Dynamic, ipilc::Dynamic>(pc);
    bounded_without_malloc<double, 2, 2, 4, 3>(pc);
    bounded_without_malloc<float, 2, 2, 4, 3>(pc);
  }
  CHECK(eigen_assert_failures == 0);
  return report("test_no_malloc");
}
