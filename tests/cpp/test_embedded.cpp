// The embedded guarantees through firmware_sim's own run (firmware_sim/sim.hpp), beyond
// test_no_malloc: float as well as double, the fixed sizes <2, 2, 4, 3> and <1, 1, 4, 3> (m = 1)
// and dynamic sizes, many batches with the reference update (UR) or without it (FR), eq. (27)'s
// disturbance, and a batch with sensor faults followed by batches that converge as before.
// After construction nothing is allocated: Eigen's allocations are caught by
// EIGEN_RUNTIME_NO_MALLOC (live only without NDEBUG), all others by a counting operator new.
#include "no_malloc.hpp"  // first: before Eigen

#include <limits>
#include <vector>

#include "check.hpp"
#include "heap_count.hpp"
#include "sim.hpp"
#include "ipilc/detail/paper_cases.hpp"

using fwsim::Index;
using fwsim::Spec;

// Runs the simulation with the heap closed; returns false if anything was allocated.
template <class Sim>
bool run_closed(Sim& sim) {
  const long news = heap_news;
  const int failures = eigen_assert_failures;
  Eigen::internal::set_is_malloc_allowed(false);
  sim.run();
  Eigen::internal::set_is_malloc_allowed(true);
  return heap_news == news && eigen_assert_failures == failures;
}

template <class Scalar, int n, int m, int N, int M>
void check_case(const Spec& base) {
  Spec faulty = base;
  const int critical = base.times[1];
  faulty.fault_iteration = 3;
  faulty.fault_samples = {0, 7, critical, base.T};  // t = T: the end_batch measurement
  fwsim::Simulation<Scalar, n, m, N, M> clean(base, true), sim(faulty, true);
  CHECK(clean.status() == ipilc::Status::ok);
  CHECK(sim.status() == ipilc::Status::ok);
  CHECK(run_closed(clean));
  CHECK(run_closed(sim));

  const Index K = sim.iterations(), T = sim.T();
  bool finite = true;
  for (Scalar u : sim.u()) finite = finite && std::isfinite(u);
  CHECK(finite);  // a failed measurement never yields a non-finite input
  for (Index k = 0; k < K; ++k) CHECK(sim.faults()[size_t(k)] == (k == 2 ? 4 : 0));
  CHECK(std::isnan(sim.errors()[2]));  // a critical output of batch 3 was not measured
  // The kept output at a failed sample is the previous batch's.
  CHECK(sim.y()[size_t(2 * (T + 1) + 7)] == sim.y()[size_t(1 * (T + 1) + 7)]);
  // Batches 1-2 are untouched; from batch 5 on the run converges as the clean one does.
  for (Index k = 0; k < 2; ++k) CHECK(sim.errors()[size_t(k)] == clean.errors()[size_t(k)]);
  for (Index k = 4; k < K; ++k) {
    const double ratio = double(sim.errors()[size_t(k)]) / double(clean.errors()[size_t(k)]);
    CHECK(ratio > 0.1 && ratio < 10.0);
  }
  if (base.eq27)  // a disturbance new in every batch is not learnt: bounded (E_p of 4 points < 1)
    CHECK(clean.errors()[size_t(K - 1)] < Scalar(1) && sim.errors()[size_t(K - 1)] < Scalar(1));
  else
    CHECK(clean.errors()[size_t(K - 1)] < Scalar(1e-4) * clean.errors()[0]);
}

// An interrupted batch (Spec::abort_*: abort_batch with the batch's undo storage), with the learning
// gain below 1: with the heap closed, the same numbers as the run without the abort, bit for bit.
template <class Scalar, int n, int m, int N, int M>
void check_abort(Spec base) {
  base.gamma = 0.5;
  for (int stop : {0, 1, 37, base.T}) {
    Spec aborted = base;
    aborted.abort_iteration = 4;
    aborted.abort_sample = stop;
    fwsim::Simulation<Scalar, n, m, N, M> plain(base, true), sim(aborted, true);
    CHECK(run_closed(plain) && run_closed(sim));
    CHECK(sim.errors() == plain.errors() && sim.u() == plain.u() && sim.y() == plain.y() && sim.r() == plain.r());
  }
}

// Case pc with the fixed reference on a plant with b = 0.4, 0.9 against the model's 1, 0.5, where
// the fixed model diverges; 30 batches.
Spec wrong_plant(const ipilc::PaperCase& pc) {
  Spec s = fwsim::paper_spec(pc, /*fixed=*/true, /*disturbed=*/false);
  s.plant_b = {0.4, 0.9};
  s.iterations = 30;
  return s;
}

// Adaptive IPILC (ipilc::Adaptive) on a plant other than the model, fixed sizes: the RLS update and
// the gains recomputed between batches allocate nothing, and the run converges where the fixed
// model diverges (FR) -- float and double.
template <class Scalar>
void check_adaptive(const ipilc::PaperCase& pc) {
  Spec s = wrong_plant(pc);
  fwsim::Simulation<Scalar, 2, 2, 4, 3> fixed(s, false);
  s.adapt = true;
  fwsim::Simulation<Scalar, 2, 2, 4, 3> adaptive(s, false);
  CHECK(fixed.status() == ipilc::Status::ok && adaptive.status() == ipilc::Status::ok);
  CHECK(run_closed(fixed) && run_closed(adaptive));
  CHECK(fixed.errors()[29] > Scalar(1e6));      // the wrong model diverges
  CHECK(adaptive.errors()[29] < Scalar(1e-4));  // the estimated one converges
  CHECK(std::abs(adaptive.model().b[0] - Scalar(0.4)) < Scalar(1e-2));
}

// ipilc::Adaptive directly: an abort between batches changes nothing (model, estimate), an abort in
// the middle of a batch followed by more steps (Controller's "begins it again") equals the batch
// run once; a failed setup leaves it not ready (step 0, end_batch NaN), as Controller.
void check_adaptive_contract() {
  using A = ipilc::Adaptive<double, 2, 2, 4, 3>;
  const ipilc::PaperCase& pc = ipilc::paper_cases[1];
  double values[4];
  const ipilc::Task<double> task = ipilc::task_of(pc, values);
  const auto model = ipilc::model_of<double, 2, 2>(pc);
  const auto tuning = ipilc::tuning_of<double, 4, 3>(pc);
  ipilc::Carima<double, 2, 2> real = model;
  real.b << 0.4, 0.9;
  const ipilc::RlsSettings<double> rls{};
  ipilc::Settings<double> fixed;
  fixed.reference = ipilc::ReferenceMode::fixed;
  std::vector<double> y1(101), u1(100), r1(101), d1(302), y2(101), u2(100), r2(101), d2(302);
  ipilc::Batch<double> b1(y1.data(), u1.data(), r1.data(), 100, d1.data()),
      b2(y2.data(), u2.data(), r2.data(), 100, d2.data());
  ipilc::initial_reference(ipilc::InitialReference::smooth, task, b1.r);
  ipilc::initial_reference(ipilc::InitialReference::smooth, task, b2.r);
  A plain, aborted;
  CHECK(plain.setup(model, tuning, task, b1, fixed, nullptr, &rls) == ipilc::Status::ok);
  CHECK(aborted.setup(model, tuning, task, b2, fixed, nullptr, &rls) == ipilc::Status::ok);
  ipilc::CarimaPlant<double, 2, 2> p1(real), p2(real);
  const auto batch = [](A& c, ipilc::CarimaPlant<double, 2, 2>& p, int steps, bool begin) {
    if (begin) {
      c.begin_batch();
      p.reset();
    }
    for (int t = 0; t < steps; ++t) p.input(c.step(p.output(0.0)));
    return steps == 100 ? c.end_batch(p.output(0.0)) : 0.0;
  };
  for (int k = 0; k < 6; ++k) {
    const double e1 = batch(plain, p1, 100, true);
    if (k == 3) {  // batch 4: 40 steps, abort, then the whole batch again without begin_batch
      batch(aborted, p2, 40, true);
      CHECK(aborted.abort_batch() == ipilc::Status::ok);
      p2.reset();
    }
    const double e2 = batch(aborted, p2, 100, k != 3);
    CHECK(e1 == e2);
    if (k == 1) {  // between batches: nothing to undo
      const auto theta = aborted.estimator().theta();
      CHECK(aborted.abort_batch() == ipilc::Status::ok);
      CHECK(aborted.estimator().theta() == theta && aborted.model().b == plain.model().b);
    }
  }
  CHECK(aborted.model().b == plain.model().b && aborted.estimator().theta() == plain.estimator().theta());
  const ipilc::RlsSettings<double> bad{2.0, 1e4, 1e-9};
  CHECK(plain.setup(model, tuning, task, b1, fixed, nullptr, &bad) == ipilc::Status::adaptation);
  plain.begin_batch();
  CHECK(plain.step(1.0) == 0.0 && std::isnan(plain.end_batch(1.0)));
}

// The divergence guard (Controller::batch_status, issue 12): the wrong model with the fixed reference
// is flagged at the first batch whose E_p exceeds 1e3 times max(sum y_r^2, E_p(1));
// the paper's cases, converged to rounding over 300 batches, are never flagged (float and double).
template <class Scalar>
void check_divergence(const ipilc::PaperCase& pc) {
  const Spec s = wrong_plant(pc);
  fwsim::Simulation<Scalar, 2, 2, 4, 3> wrong(s, false);
  CHECK(run_closed(wrong));
  const Index d = wrong.diverged_at();
  CHECK(d >= 2 && d < 30);
  const std::vector<Scalar>& e = wrong.errors();
  Scalar level = 0;  // the rule, written again: from batch 2 on, 1e3 x max(sum y_r^2, E_p(1))
  for (double v : pc.values) level += Scalar(v * v);
  level = std::max(level, e[0]);
  for (Index k = 1; k < d; ++k) CHECK((e[size_t(k)] > Scalar(1e3) * level) == (k == d - 1));
  for (bool fixed : {false, true}) {
    Spec ok = fwsim::paper_spec(pc, fixed, /*disturbed=*/false);
    ok.iterations = 300;
    fwsim::Simulation<Scalar, 2, 2, 4, 3> converged(ok, false);
    CHECK(run_closed(converged));
    CHECK(converged.diverged_at() == 0 && converged.errors()[299] < Scalar(1e-6) * converged.errors()[0]);
  }
}

// The guard's other case, and its factor's rule (double only: the range is the point).
void check_overflow_is_divergence() {
  // An input that overflows: the largest gain the weights allow (1 / (2 sqrt S) for b1^2 = S),
  // a target at the signal limit, and u(.,k-1) at the top of the range: u(t,k-1) + v is inf, the
  // fallback is used, and that is divergence. (A memory like that is refused by setup, Status::memory,
  // as an input beyond signal_limit: it is written here between batches, where the caller may.)
  const int times[1] = {3};
  const double target[1] = {4e153};
  const ipilc::Task<double> task{times, target, 1, 5};
  std::vector<double> y(6, 0.0), u(5, std::numeric_limits<double>::max()), r(6, 0.0);
  const ipilc::Batch<double> batch(y.data(), u.data(), r.data(), 5);
  ipilc::Carima<double> model;
  model.a = Eigen::VectorXd::Constant(1, -0.5);
  model.b = Eigen::VectorXd::Constant(1, 1e-150);
  const ipilc::Tuning<double> tuning{Eigen::MatrixXd::Identity(2, 2), Eigen::MatrixXd::Constant(1, 1, 1e-300)};
  ipilc::Controller<double> ctl;
  ipilc::Settings<double> settings{ipilc::ReferenceMode::fixed, 0.0, ipilc::Start::memory, 1.0};
  CHECK(ctl.setup(model, tuning, task, batch, settings) == ipilc::Status::memory);
  settings.start = ipilc::Start::rest;
  CHECK(ctl.setup(model, tuning, task, batch, settings) == ipilc::Status::divergence);
  settings.divergence = std::nan("");
  CHECK(ctl.setup(model, tuning, task, batch, settings) == ipilc::Status::divergence);
  settings.divergence = std::numeric_limits<double>::infinity();  // off: overflow still counts
  CHECK(ctl.setup(model, tuning, task, batch, settings) == ipilc::Status::ok);
  std::fill(u.begin(), u.end(), std::numeric_limits<double>::max());
  ctl.begin_batch();
  for (Index t = 0; t < 5; ++t) CHECK(std::isfinite(ctl.step(0.0)));
  ctl.end_batch(0.0);
  CHECK(ctl.faults() > 0 && ctl.batch_status() == ipilc::Status::diverging);
  ctl.begin_batch();
  CHECK(ctl.batch_status() == ipilc::Status::ok);  // a verdict per batch
}

// The supervisor beside the guard (Controller::batch_status): a stall where bounds keep the target
// out of reach, growth below the guard's level, neither on a run that converges, and its settings' rule.
void check_supervisor() {
  const int times[1] = {3};
  const double target[1] = {10.0};
  const ipilc::Task<double> task{times, target, 1, 5};
  std::vector<double> y(6), u(5), r(6, 0.0);
  const ipilc::Batch<double> batch(y.data(), u.data(), r.data(), 5);
  ipilc::Carima<double> model;
  model.a = Eigen::VectorXd::Constant(1, -0.5);
  model.b = Eigen::VectorXd::Constant(1, 1.0);
  const ipilc::Tuning<double> tuning{Eigen::MatrixXd::Identity(2, 2) * 5.0, Eigen::MatrixXd::Identity(1, 1)};
  const double u_max = 1.0;  // y(3) <= 1 + 0.5 + 0.25 < 10: the target is out of reach
  ipilc::Constraints<double> bounds;
  bounds.u_max = ipilc::Bound<double>{&u_max, 1};
  ipilc::Controller<double, ipilc::Dynamic, ipilc::Dynamic, ipilc::Dynamic, ipilc::Dynamic, ipilc::QpLimiter> ctl;
  ipilc::CarimaPlant<double> plant(model);
  const auto batch_on = [&](auto&& measure) {
    ctl.begin_batch();
    plant.reset();
    for (Index t = 0; t < 5; ++t) plant.input(ctl.step(measure(t, plant.output(0.0))));
    ctl.end_batch(measure(5, plant.output(0.0)));
    return ctl.batch_status();
  };
  const auto as_is = [](Index, double v) { return v; };
  CHECK(ctl.setup(model, tuning, task, batch, {}, &bounds) == ipilc::Status::ok);
  Index stalled_at = 0;
  for (Index k = 1; k <= 40; ++k) {
    const ipilc::Status v = batch_on(as_is);
    CHECK(v == ipilc::Status::ok || v == ipilc::Status::stalled);
    if (v == ipilc::Status::stalled && stalled_at == 0) stalled_at = k;
  }
  // The inputs reach u_max and stay: a stall once they have stood still for the window.
  CHECK(stalled_at > ipilc::Defaults::window && stalled_at < 30);
  ipilc::Settings<double> off;
  off.window = 0;
  CHECK(ctl.setup(model, tuning, task, batch, off, &bounds) == ipilc::Status::ok);
  for (Index k = 1; k <= 40; ++k) CHECK(batch_on(as_is) == ipilc::Status::ok);

  // Without bounds the target is reached: no verdict.
  CHECK(ctl.setup(model, tuning, task, batch, {}, nullptr) == ipilc::Status::ok);
  for (Index k = 1; k <= 40; ++k) CHECK(batch_on(as_is) == ipilc::Status::ok);

  // Growth: a sensor whose error at t = 3 grows by 1.5 each batch, from 0.01; E_p = 1e-4 1.5^(2k)
  // stays far below the guard's level (1e3 sum y_r^2 = 1e5) for these 25 batches, and rises in
  // every one: rising from the batch whose E_p passes growth times the best, after `window` rises.
  CHECK(ctl.setup(model, tuning, task, batch, {}, nullptr) == ipilc::Status::ok);
  double drift = 0.01;
  Index rising_at = 0;
  for (Index k = 1; k <= 25; ++k, drift *= 1.5) {
    const ipilc::Status v = batch_on([&](Index t, double v) { return t == 3 ? target[0] - drift : v; });
    CHECK(v == ipilc::Status::ok || v == ipilc::Status::rising);
    if (v == ipilc::Status::rising && rising_at == 0) rising_at = k;
  }
  CHECK(rising_at == ipilc::Defaults::window + 1);  // rises from batch 2 on; 1.5^20 > 10 long before
  CHECK(ctl.level() == 100.0);                      // the guard never fired: its level is sum y_r^2

  ipilc::Settings<double> bad;
  bad.window = -1;
  CHECK(bad.check() == ipilc::Status::supervision);
  bad = {};
  bad.tolerance = std::numeric_limits<double>::quiet_NaN();
  CHECK(bad.check() == ipilc::Status::supervision);
  bad.tolerance = std::numeric_limits<double>::infinity();
  CHECK(bad.check() == ipilc::Status::supervision);
  bad = {};
  bad.growth = 1.0;
  CHECK(bad.check() == ipilc::Status::supervision);
  CHECK(ctl.setup(model, tuning, task, batch, bad, nullptr) == ipilc::Status::supervision);
}

int main() {
  // The guards are live: an Eigen allocation and an operator new under them are caught.
  const long news = heap_news;
  Eigen::internal::set_is_malloc_allowed(false);
  {
    Eigen::VectorXd probe(16);
    (void)probe;
  }
  Eigen::internal::set_is_malloc_allowed(true);
  CHECK(eigen_assert_failures == 1);
  eigen_assert_failures = 0;
  {
    int* p = new int(3);
    delete p;
  }
  CHECK(heap_news == news + 1);

  constexpr int D = ipilc::Dynamic;
  for (const ipilc::PaperCase& pc : ipilc::paper_cases) {
    for (bool fixed : {false, true}) {
      Spec s = fwsim::paper_spec(pc, fixed, /*disturbed=*/!fixed);  // UR with eq. (27), FR without
      s.iterations = 12;
      check_case<double, 2, 2, 4, 3>(s);
      check_case<float, 2, 2, 4, 3>(s);
      check_case<double, D, D, D, D>(s);
      check_case<float, D, D, D, D>(s);
      check_abort<double, 2, 2, 4, 3>(s);
      check_abort<float, D, D, D, D>(s);
    }
  }

  check_adaptive_contract();
  check_adaptive<double>(ipilc::paper_cases[1]);
  for (const ipilc::PaperCase& pc : ipilc::paper_cases) {
    check_divergence<double>(pc);
    check_divergence<float>(pc);
  }
  check_overflow_is_divergence();
  check_supervisor();
  check_adaptive<float>(ipilc::paper_cases[1]);

  // m = 1, fixed sizes: the instantiation without past inputs agrees with the dynamic one.
  Spec first;
  first.a = {-0.9};
  first.b = {0.5};
  first.times = {10, 25, 40};
  first.values = {1.0, -1.0, 2.0};
  first.T = 50;
  first.iterations = 12;
  check_case<double, 1, 1, 4, 3>(first);
  check_case<float, 1, 1, 4, 3>(first);
  fwsim::Simulation<double, 1, 1, 4, 3> fx(first, true);
  fwsim::Simulation<double, D, D, D, D> dy(first, true);
  CHECK(run_closed(fx) && run_closed(dy));
  for (Index k = 0; k < fx.iterations(); ++k) CHECK(close(fx.errors()[size_t(k)], dy.errors()[size_t(k)], 1e-12));

  // A fixed instantiation refuses a case of other sizes instead of asserting.
  first.N = 5;
  CHECK((fwsim::Simulation<double, 1, 1, 4, 3>(first, false).status() == ipilc::Status::bad_size));

  CHECK(eigen_assert_failures == 0);
  return report("test_embedded");
}
