// The multivariable controller (docs/mimo.md): a decoupled 2x2 is two SISO controllers (to 1e-12),
// the fixed-size Wood-Berry instantiation equals the dynamic one and converges, the step allocates
// nothing (EIGEN_RUNTIME_NO_MALLOC), ipilc::WoodBerryLoop's batch is ipilc::run's, and the channel
// rules refuse what does not fit. Input bounds (QpLimiter): bounds that never bind change nothing,
// bit for bit; the bounds hold; a decoupled 2x2 is two SISO constrained controllers; fixed sizes
// equal dynamic ones and allocate nothing.
#include "no_malloc.hpp"  // first: before Eigen

#include <cmath>
#include <algorithm>
#include <limits>
#include <random>
#include <vector>

#include "check.hpp"
#include "ipilc.hpp"
#include "ipilc/detail/paper_cases.hpp"
#include "ipilc/detail/wood_berry.hpp"

using ipilc::Index;
constexpr int D = ipilc::Dynamic;

// E_p of K batches of one SISO paper case, with the fixed reference; with bounds, the constrained
// controller (its inputs of every batch into u_all).
std::vector<double> siso_errors(const ipilc::PaperCase& pc, Index K, std::vector<double>& y_last,
                                const ipilc::Constraints<double>* bounds = nullptr,
                                std::vector<double>* u_all = nullptr) {
  const auto model = ipilc::model_of<double>(pc);
  double values[4];
  const auto task = ipilc::task_of(pc, values);
  const Index T = pc.T;
  std::vector<double> y(T + 1), u(T), r(T + 1), e(K);
  ipilc::Batch<double> batch(y.data(), u.data(), r.data(), T);
  ipilc::initial_reference(ipilc::InitialReference::smooth, task, batch.r);
  ipilc::Controller<double, D, D, D, D, ipilc::QpLimiter> ctl;
  CHECK(ctl.setup(model, ipilc::tuning_of<double>(pc), task, batch, {}, bounds) == ipilc::Status::ok);
  ipilc::CarimaPlant<double> plant(model);
  for (Index k = 0; k < K; ++k) {
    ctl.begin_batch();
    plant.reset();
    for (Index t = 0; t < T; ++t) plant.input(ctl.step(plant.output(0)));
    e[k] = ctl.end_batch(plant.output(0));
    if (u_all) u_all->insert(u_all->end(), u.begin(), u.end());
  }
  y_last = y;
  return e;
}

// Two paper cases side by side as one decoupled 2x2 (A, B, Q, S block diagonal): the same E_p sum
// and the same outputs as the two SISO runs. With bounds (input i's are channel i's, given per
// input to the 2x2), the sample's QP separates into the two SISO ones: the same optimum, to
// rounding, and the same inputs.
void decoupled_is_two_siso(int case0 = 0, int case1 = 1, const ipilc::Constraints<double>* bounds0 = nullptr,
                           const ipilc::Constraints<double>* bounds1 = nullptr,
                           const ipilc::Constraints<double>* bounds = nullptr, double tol = 1e-12) {
  const Index K = 8, T = 100, N = 4, M = 3;
  const ipilc::PaperCase* pcs[2] = {&ipilc::paper_cases[case0], &ipilc::paper_cases[case1]};
  std::vector<double> y1, y2, u1, u2;
  const auto e1 = siso_errors(*pcs[0], K, y1, bounds0, &u1);
  const auto e2 = siso_errors(*pcs[1], K, y2, bounds1, &u2);
  ipilc::Carima<double, D, D, D, D> model;
  model.a.setZero(4, 2);
  model.b.setZero(4, 2);
  for (int j = 0; j < 2; ++j)
    for (int i = 0; i < 2; ++i) {
      model.a(i * 2 + j, j) = pcs[j]->a[i];
      model.b(i * 2 + j, j) = pcs[j]->b[i];
    }
  ipilc::Tuning<double, D, D, D, D> tuning{5.0 * Eigen::MatrixXd::Identity(N * 2, N * 2),
                                           Eigen::MatrixXd::Identity(M * 2, M * 2)};
  // The points of both cases, ordered by time then output.
  std::vector<int> times, outputs;
  std::vector<double> values;
  for (int t = 1; t <= T; ++t)
    for (int j = 0; j < 2; ++j)
      for (int i = 0; i < 4; ++i)
        if (pcs[j]->times[i] == t) {
          times.push_back(t);
          outputs.push_back(j);
          values.push_back(pcs[j]->values[i]);
        }
  const ipilc::Task<double> task{times.data(), values.data(), Index(times.size()), T, outputs.data(), 2};
  std::vector<double> y(2 * (T + 1)), u(2 * T), r(2 * (T + 1));
  ipilc::Batch<double> batch(y.data(), u.data(), r.data(), T, ipilc::Channels{2, 2});
  ipilc::initial_reference(ipilc::InitialReference::smooth, task, batch.r);
  ipilc::Controller<double, D, D, D, D, ipilc::QpLimiter, D, D> ctl;
  CHECK(ctl.setup(model, tuning, task, batch, {}, bounds) == ipilc::Status::ok);
  CHECK(ctl.gains().full_rank);
  ipilc::CarimaPlant<double, D, D, D, D> plant(model);
  double yt[2], ut[2], worst_u = 0;
  Index relaxed = 0;
  for (Index k = 0; k < K; ++k) {
    ctl.begin_batch();
    plant.reset();
    for (Index t = 0; t < T; ++t) {
      plant.output(nullptr, yt);
      ctl.step(yt, ut);
      plant.input(ut);
      const double a = u1[size_t(k * T + t)], b = u2[size_t(k * T + t)];
      const double d = std::fmax(std::fabs(ut[0] - a) / (1 + std::fabs(a)), std::fabs(ut[1] - b) / (1 + std::fabs(b)));
      worst_u = std::fmax(worst_u, d);
    }
    plant.output(nullptr, yt);
    const double ep = ctl.end_batch(yt);
    relaxed += ctl.relaxed();
    CHECK(close(ep, e1[k] + e2[k], tol));
  }
  if (!(worst_u <= tol))
    std::printf("decoupled: worst input difference %.3g (bounds %d)\n", worst_u, bounds != nullptr);
  CHECK(worst_u <= tol);
  double worst = 0;
  for (Index t = 0; t <= T; ++t)
    worst = std::fmax(worst, std::fmax(std::fabs(y[2 * t] - y1[t]) / (1 + std::fabs(y1[t])),
                                       std::fabs(y[2 * t + 1] - y2[t]) / (1 + std::fabs(y2[t]))));
  CHECK(worst <= tol);
  if (bounds) {  // the bounds bind: each input sits on them somewhere
    for (int i = 0; i < 2; ++i) {
      const std::vector<double>& ui = i == 0 ? u1 : u2;
      const double hi = (i == 0 ? bounds0 : bounds1)->u_max.values[0];
      CHECK(*std::max_element(ui.begin(), ui.end()) == hi);
    }
  }
}

// The Wood-Berry loop of the tests below: the task, the batch memory (an undo buffer with it when
// asked, for abort_batch) from the smooth initial reference, and a controller of type Ctl set up on
// a model with the case's tuning (WB::Q, WB::S on every output and move).
template <class Ctl>
struct WoodBerryRun {
  using WB = ipilc::WoodBerry;
  static constexpr int T = WB::T;
  double values[WB::s];
  const ipilc::Task<double> task = ipilc::wood_berry_task<double>(values);
  const typename Ctl::TuningT tuning{WB::Q * Eigen::MatrixXd::Identity(WB::N * 2, WB::N * 2),
                                     WB::S* Eigen::MatrixXd::Identity(WB::M * 2, WB::M * 2)};
  typename Ctl::Model m;
  std::vector<double> y = std::vector<double>(2 * (T + 1)), u = std::vector<double>(2 * T),
                      r = std::vector<double>(2 * (T + 1)), undo;
  ipilc::Batch<double> batch;

  explicit WoodBerryRun(bool with_undo)
      : undo(with_undo ? 2 * 2 * (T + 1) + 2 * T : 0),
        batch(y.data(), u.data(), r.data(), T, ipilc::Channels{2, 2}, with_undo ? undo.data() : nullptr) {
    ipilc::initial_reference(ipilc::InitialReference::smooth, task, batch.r);
  }
  WoodBerryRun(const WoodBerryRun&) = delete;  // the task and the batch view its arrays
  WoodBerryRun& operator=(const WoodBerryRun&) = delete;

  template <class Model>
  ipilc::Status setup(Ctl& ctl, const Model& model, const ipilc::Constraints<double>* bounds = nullptr) {
    m = typename Ctl::Model{model.a, model.b};
    return ctl.setup(m, tuning, task, batch, {}, bounds);
  }

  // One batch of ctl against plant: its E_p. step_no_malloc: each step with Eigen's heap closed.
  template <class Plant>
  double run_batch(Ctl& ctl, Plant& plant, bool step_no_malloc = false) {
    double yt[2], ut[2];
    ctl.begin_batch();
    plant.reset();
    for (Index t = 0; t < T; ++t) {
      plant.output(nullptr, yt);
      if (step_no_malloc) Eigen::internal::set_is_malloc_allowed(false);
      ctl.step(yt, ut);
      if (step_no_malloc) Eigen::internal::set_is_malloc_allowed(true);
      plant.input(ut);
    }
    plant.output(nullptr, yt);
    return ctl.end_batch(yt);
  }
};

// Wood-Berry: K batches with the instantiation Ctl, then an aborted one; E_p of each. no_malloc: the
// steps, end_batch and abort_batch with Eigen's heap closed (any size fixed or dynamic).
template <class Ctl, class Plant>
std::vector<double> wood_berry_errors(Index K, bool no_malloc) {
  const auto model = ipilc::wood_berry_model<double>();
  WoodBerryRun<Ctl> wb(true);
  Ctl ctl;
  CHECK(wb.setup(ctl, model) == ipilc::Status::ok);
  CHECK(ctl.gains().full_rank);  // N = 12 >= M + 3
  Plant plant(typename Plant::Model{model.a, model.b});
  std::vector<double> e(K);
  const int failures = eigen_assert_failures;  // Eigen's malloc guard counts here
  if (no_malloc) Eigen::internal::set_is_malloc_allowed(false);
  for (Index k = 0; k < K; ++k) e[k] = wb.run_batch(ctl, plant);
  // An aborted batch puts the memory back: the next batch is as if it never ran.
  const std::vector<double> y_before = wb.y, u_before = wb.u, r_before = wb.r;
  double yt[2], ut[2];
  ctl.begin_batch();
  plant.reset();
  for (Index t = 0; t < wb.T / 2; ++t) {
    plant.output(nullptr, yt);
    yt[1] += 0.3;  // a disturbed batch, then aborted
    ctl.step(yt, ut);
    plant.input(ut);
  }
  CHECK(ctl.abort_batch() == ipilc::Status::ok);
  if (no_malloc) Eigen::internal::set_is_malloc_allowed(true);
  CHECK(eigen_assert_failures == failures);
  CHECK(wb.y == y_before && wb.u == u_before && wb.r == r_before);
  return e;
}

void wood_berry_fixed_equals_dynamic() {
  using WB = ipilc::WoodBerry;
  const Index K = 20;
  const auto fixed = wood_berry_errors<ipilc::Controller<double, WB::n, WB::m, WB::N, WB::M, ipilc::NoLimiter, 2, 2>,
                                       ipilc::CarimaPlant<double, WB::n, WB::m, 2, 2>>(K, true);
  const auto dynamic = wood_berry_errors<ipilc::Controller<double, D, D, D, D, ipilc::NoLimiter, D, D>,
                                         ipilc::CarimaPlant<double, D, D, D, D>>(K, true);
  for (Index k = 0; k < K; ++k) CHECK(close(fixed[size_t(k)], dynamic[size_t(k)], 1e-12));
  CHECK(fixed[0] > 0.01);                 // the first batch misses the points
  CHECK(fixed[K - 1] < 1e-6 * fixed[0]);  // and the loop learns them (the plant is the model)
}

// ipilc::WoodBerryLoop, the named case as firmware_sim, the Cortex-M4 image and ipilc_bench run it:
// its batch() (the M4 image's loop, which times the step) gives ipilc::run's E_p bit for bit and
// allocates nothing, and the loop learns.
void wood_berry_loop() {
  using Loop = ipilc::WoodBerryLoop<double>;
  constexpr Index K = 20;
  static Loop by_batch, by_run;  // static: 2 x 16 KB
  CHECK(by_batch.setup(Loop::settings()) == ipilc::Status::ok);
  CHECK(by_run.setup(Loop::settings()) == ipilc::Status::ok);
  std::vector<double> e(K), e_run(K);
  std::vector<Index> faults(K);
  const int failures = eigen_assert_failures;
  Eigen::internal::set_is_malloc_allowed(false);
  for (Index k = 0; k < K; ++k)
    e[size_t(k)] = by_batch.batch([&](Index, const double* y, double* u) { by_batch.ctl.step(y, u); });
  Eigen::internal::set_is_malloc_allowed(true);
  CHECK(eigen_assert_failures == failures);
  const ipilc::Record<double> rec{e_run.data(), faults.data(), nullptr, nullptr, nullptr, 0};
  CHECK(by_run.run(K, rec) == ipilc::Status::ok);
  CHECK(e == e_run);
  CHECK(e[0] > 0.07 && e[K - 1] < 1e-6 * e[0]);  // 0.0775, then 8.6e-10: the model is first order per row
}

// The rules of the channels, in the core's words (Status).
void channel_rules() {
  using WB = ipilc::WoodBerry;
  auto model = ipilc::wood_berry_model<double>();
  double values[WB::s];
  auto task = ipilc::wood_berry_task<double>(values);
  const Index T = WB::T;
  ipilc::Tuning<double, D, D, D, D> tuning{Eigen::MatrixXd::Identity(24, 24), Eigen::MatrixXd::Identity(6, 6)};
  std::vector<double> y(2 * (T + 1)), u(2 * T), r(2 * (T + 1));
  ipilc::Batch<double> batch(y.data(), u.data(), r.data(), T, ipilc::Channels{2, 2});
  ipilc::Controller<double, D, D, D, D, ipilc::NoLimiter, D, D> ctl;
  CHECK(ctl.setup(model, tuning, task, batch) == ipilc::Status::ok);
  // Q not (N ny) square: the channels.
  ipilc::Tuning<double, D, D, D, D> odd{Eigen::MatrixXd::Identity(23, 23), Eigen::MatrixXd::Identity(6, 6)};
  CHECK(ctl.setup(model, odd, task, batch) == ipilc::Status::channels);
  // N = 3 does not exceed the steam's dead time of 3 samples: no move of it is seen.
  ipilc::Tuning<double, D, D, D, D> shortN{Eigen::MatrixXd::Identity(6, 6), Eigen::MatrixXd::Identity(6, 6)};
  CHECK(ctl.setup(model, shortN, task, batch) == ipilc::Status::delay);
  // N = 5, M = 3: set up, but G is rank deficient (5 < 3 + 3).
  ipilc::Tuning<double, D, D, D, D> rank{Eigen::MatrixXd::Identity(10, 10), Eigen::MatrixXd::Identity(6, 6)};
  CHECK(ctl.setup(model, rank, task, batch) == ipilc::Status::ok && !ctl.gains().full_rank);
  // The batch memory of one input, the task of one output.
  ipilc::Batch<double> narrow(y.data(), u.data(), r.data(), T, ipilc::Channels{2, 1});
  CHECK(ctl.setup(model, tuning, task, narrow) == ipilc::Status::channels);
  ipilc::Task<double> one = task;  // the first point alone, on the only output
  one.s = 1;
  one.ny = 1;
  one.outputs = nullptr;
  CHECK(ctl.setup(model, tuning, one, batch) == ipilc::Status::channels);
  // Points out of order, or on an output the task does not have.
  int times[2] = {30, 20}, outs[2] = {0, 1};
  double vals[2] = {1, 1};
  ipilc::Task<double> bad{times, vals, 2, T, outs, 2};
  CHECK(bad.check() == ipilc::Status::times);
  int same[2] = {20, 20}, back[2] = {1, 0}, high[2] = {0, 2};
  CHECK((ipilc::Task<double>{same, vals, 2, T, back, 2}.check()) == ipilc::Status::points);
  CHECK((ipilc::Task<double>{same, vals, 2, T, high, 2}.check()) == ipilc::Status::points);
  CHECK((ipilc::Task<double>{same, vals, 2, T, outs, 2}.check()) == ipilc::Status::ok);
  // An input that reaches no output.
  auto deaf = model;
  deaf.b.col(1).setZero();
  CHECK(deaf.check() == ipilc::Status::unreachable);
  // A stacked a that is not (n ny) x ny.
  ipilc::Carima<double, D, D, D, D> ragged{Eigen::MatrixXd::Ones(3, 2), model.b};
  CHECK(ragged.check() == ipilc::Status::channels);
  // The input delays: reflux 1 (G11 has 1 sample of dead time), steam 3.
  CHECK(model.input_delay(0) == 1 && model.input_delay(1) == 3 && model.delay() == 3);
}

// A sample with one output lost (conventions §8): every input falls back to u(t,k-1), one fault is
// counted, the measured output is recorded and the lost one keeps y(t,k-1); a lost critical output
// makes E_p NaN.
void partial_loss() {
  using WB = ipilc::WoodBerry;
  constexpr int T = WB::T;
  const auto model = ipilc::wood_berry_model<double>();
  double values[WB::s];
  const auto task = ipilc::wood_berry_task<double>(values);
  ipilc::Tuning<double, D, D, D, D> tuning{Eigen::MatrixXd::Identity(WB::N * 2, WB::N * 2),
                                           Eigen::MatrixXd::Identity(WB::M * 2, WB::M * 2)};
  std::vector<double> y(2 * (T + 1)), u(2 * T), r(2 * (T + 1));
  ipilc::Batch<double> batch(y.data(), u.data(), r.data(), T, ipilc::Channels{2, 2});
  ipilc::initial_reference(ipilc::InitialReference::smooth, task, batch.r);
  ipilc::Controller<double, D, D, D, D, ipilc::NoLimiter, D, D> ctl;
  CHECK(ctl.setup(model, tuning, task, batch) == ipilc::Status::ok);
  ipilc::CarimaPlant<double, D, D, D, D> plant(model);
  double yt[2], ut[2];
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (int k = 0; k < 4; ++k) {
    const std::vector<double> y_prev = y, u_prev = u;
    ctl.begin_batch();
    plant.reset();
    bool fell_back = true, kept = true;
    for (Index t = 0; t < T; ++t) {
      plant.output(nullptr, yt);
      const bool lose = k == 3 && (t == 5 || t == 20);  // y2 at t = 5, y1 at the critical t = 20
      const double measured = yt[t == 5 ? 0 : 1];
      if (lose) yt[t == 5 ? 1 : 0] = nan;
      ctl.step(yt, ut);
      if (lose) {
        fell_back = fell_back && ut[0] == u_prev[2 * t] && ut[1] == u_prev[2 * t + 1];
        const Index lost = t == 5 ? 1 : 0;
        kept = kept && y[2 * t + lost] == y_prev[2 * t + lost] && y[2 * t + 1 - lost] == measured;
      }
      plant.input(ut);
    }
    plant.output(nullptr, yt);
    const double ep = ctl.end_batch(yt);
    CHECK(fell_back && kept);
    CHECK(ctl.faults() == (k == 3 ? 2 : 0));
    CHECK(k == 3 ? std::isnan(ep) : std::isfinite(ep));
  }
}

// Fixed orders and horizons beside dynamic channels: the stacked sizes must hold exactly n, m blocks
// and N, M samples (Status::bad_size), else the step would read past the gains.
void fixed_sizes_dynamic_channels() {
  using WB = ipilc::WoodBerry;
  constexpr int T = WB::T;
  const auto model = ipilc::wood_berry_model<double>();
  double values[WB::s];
  const auto task = ipilc::wood_berry_task<double>(values);
  std::vector<double> y(2 * (T + 1)), u(2 * T), r(2 * (T + 1));
  ipilc::Batch<double> batch(y.data(), u.data(), r.data(), T, ipilc::Channels{2, 2});
  using Ctl = ipilc::Controller<double, WB::n, WB::m, WB::N, WB::M, ipilc::NoLimiter, D, D>;
  typename Ctl::Model m{model.a, model.b};
  auto tuning = [](Index NN, Index MM) {
    return typename Ctl::TuningT{Eigen::MatrixXd::Identity(NN * 2, NN * 2), Eigen::MatrixXd::Identity(MM * 2, MM * 2)};
  };
  Ctl ctl;
  CHECK(ctl.setup(m, tuning(WB::N, WB::M), task, batch) == ipilc::Status::ok);
  CHECK(ctl.setup(m, tuning(WB::N - 3, WB::M), task, batch) == ipilc::Status::bad_size);
  CHECK(ctl.setup(m, tuning(WB::N + 1, WB::M), task, batch) == ipilc::Status::bad_size);
  CHECK(ctl.setup(m, tuning(WB::N, WB::M - 1), task, batch) == ipilc::Status::bad_size);
  typename Ctl::Model short_a{model.a.topRows(2), model.b};  // n = 1 blocks for a fixed n = 2
  CHECK(short_a.check() == ipilc::Status::bad_size);
  CHECK(ctl.setup(short_a, tuning(WB::N, WB::M), task, batch) == ipilc::Status::bad_size);
  typename Ctl::Model long_b{model.a, Eigen::MatrixXd::Ones(20, 2)};  // m = 10 blocks for a fixed m = 9
  CHECK(long_b.check() == ipilc::Status::bad_size);
}

// Wood-Berry with input bounds: K batches of the controller's model against the column
// (WoodBerryLoop's case) with the controller type Ctl; E_p of each, every input into u_all, the
// samples relaxed. no_malloc: the steps and end_batch with Eigen's heap closed.
template <class Ctl>
std::vector<double> wood_berry_bounded(Index K, const ipilc::Constraints<double>* bounds, std::vector<double>& u_all,
                                       Index& relaxed, bool no_malloc = false) {
  const auto column = ipilc::wood_berry_model<double>();
  WoodBerryRun<Ctl> wb(false);
  static Ctl ctl;  // (static: the fixed sizes' gains are large for the stack)
  CHECK(wb.setup(ctl, ipilc::wood_berry_first_order<double>(), bounds) == ipilc::Status::ok);
  ipilc::CarimaPlant<double, D, D, D, D> plant(column);
  std::vector<double> e(K);
  relaxed = 0;
  u_all.clear();
  const int failures = eigen_assert_failures;
  for (Index k = 0; k < K; ++k) {
    e[size_t(k)] = wb.run_batch(ctl, plant, no_malloc);
    relaxed += ctl.relaxed();
    u_all.insert(u_all.end(), wb.u.begin(), wb.u.end());
  }
  CHECK(eigen_assert_failures == failures);
  return e;
}

void wood_berry_input_bounds() {
  using WB = ipilc::WoodBerry;
  using Fixed = ipilc::Controller<double, WB::n1, WB::m1, WB::N, WB::M, ipilc::QpLimiter, 2, 2>;
  using Dyn = ipilc::Controller<double, D, D, D, D, ipilc::QpLimiter, D, D>;
  const Index K = 15, T = WB::T;
  std::vector<double> u_free, u_loose, u_fixed, u_dyn;
  Index relaxed = 0;
  // Bounds that never bind (the unconstrained inputs peak at 0.48): bit for bit the unconstrained
  // controller, at fixed and at dynamic sizes.
  const double wide_lo[2] = {-10, -10}, wide_hi[2] = {10, 10}, wide_du[1] = {5};
  const ipilc::Constraints<double> wide{{wide_lo, 2}, {wide_hi, 2}, {wide_du, 1}, {}};
  const auto free = wood_berry_bounded<ipilc::Controller<double, WB::n1, WB::m1, WB::N, WB::M, ipilc::NoLimiter, 2, 2>>(
      K, nullptr, u_free, relaxed);
  CHECK(wood_berry_bounded<Fixed>(K, &wide, u_loose, relaxed) == free && u_loose == u_free && relaxed == 0);
  const auto free_dyn =
      wood_berry_bounded<ipilc::Controller<double, D, D, D, D, ipilc::NoLimiter, D, D>>(K, nullptr, u_free, relaxed);
  CHECK(wood_berry_bounded<Dyn>(K, &wide, u_loose, relaxed) == free_dyn && u_loose == u_free && relaxed == 0);
  // The research code's box (each input within 5 % of its steady value): never left, at fixed and
  // dynamic sizes alike (to 1e-12), with no heap at fixed sizes; E_p falls, to the floor the box allows.
  double lo[2], hi[2];
  ipilc::wood_berry_box(lo, hi);
  const ipilc::Constraints<double> box{{lo, 2}, {hi, 2}, {}, {}};
  const auto ef = wood_berry_bounded<Fixed>(K, &box, u_fixed, relaxed, true);
  CHECK(relaxed == 0);  // amplitude bounds alone always admit a solution
  const auto ed = wood_berry_bounded<Dyn>(K, &box, u_dyn, relaxed, true);
  bool inside = true, on_bound = false;
  double worst = 0;
  for (size_t j = 0; j < u_fixed.size(); ++j) {
    const int i = int(j % 2);
    inside = inside && u_fixed[j] >= lo[i] && u_fixed[j] <= hi[i] && u_dyn[j] >= lo[i] && u_dyn[j] <= hi[i];
    on_bound = on_bound || u_fixed[j] == lo[i] || u_fixed[j] == hi[i];
    worst = std::fmax(worst, std::fabs(u_fixed[j] - u_dyn[j]));
  }
  CHECK(inside && on_bound && worst <= 1e-12);
  for (Index k = 0; k < K; ++k) CHECK(close(ef[size_t(k)], ed[size_t(k)], 1e-10));
  CHECK(ef[K - 1] < 0.5 * ef[0] && ef[K - 1] > 1e3 * free[K - 1]);  // the box keeps the points at t = 20 out of reach
  // Rate and increment bounds beside the box (per input: u2's rate tighter), loose enough to admit
  // a solution at every sample (nothing relaxed): each holds to rounding.
  const double du[2] = {0.02, 0.01}, vm[1] = {0.05};
  const ipilc::Constraints<double> all{{lo, 2}, {hi, 2}, {du, 2}, {vm, 1}};
  const auto ea = wood_berry_bounded<Fixed>(K, &all, u_fixed, relaxed, true);
  const double eps = 1e-12;
  bool held = true;
  for (Index k = 0; k < K; ++k)
    for (Index t = 0; t < T; ++t)
      for (int i = 0; i < 2; ++i) {
        const double x = u_fixed[size_t((k * T + t) * 2 + i)];
        const double before = t > 0 ? u_fixed[size_t((k * T + t - 1) * 2 + i)] : 0.0;
        const double last = k > 0 ? u_fixed[size_t(((k - 1) * T + t) * 2 + i)] : 0.0;
        held = held && x >= lo[i] && x <= hi[i];
        if (t > 0) held = held && std::fabs(x - before) <= du[i] + eps;
        if (k > 0) held = held && std::fabs(x - last) <= vm[0] + eps;
      }
  CHECK(std::isfinite(ea[K - 1]));
  std::printf("wood-berry bounded: E_p %.4g -> %.4g (box), %.4g -> %.4g (box, rate, increment), relaxed %ld\n", ef[0],
              ef[K - 1], ea[0], ea[K - 1], long(relaxed));
  // Relaxed: every sample of batch 1 (u(.,0) = 0 lies 0.29 from the box: v_max cannot hold) and
  // t = 0 of the others (the rate from rest, u(-1,k) = 0, cannot reach the box); nothing else.
  CHECK(held && relaxed == T + K - 1);
}

// The sample QP of two inputs whose metric does not couple them (W block diagonal in the
// time-major order) is the two SISO QPs: on random problems (1-3 moves, every kind of bound, some
// relaxed), the same V to rounding, each input's kept kinds, the most relaxed reported.
void separable_qp() {
  std::mt19937 rng(20261224);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  int ran = 0, relaxed = 0;
  double worst = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    const Index Mt = 1 + trial % 3, nv = 2 * Mt;
    Eigen::MatrixXd W = Eigen::MatrixXd::Zero(nv, nv), Ws[2];
    double up[2][3], umin[2][3], umax[2][3], du[2][3], vm[2][3], last[2];
    Eigen::VectorXd xs[2], x(nv);
    for (int i = 0; i < 2; ++i) {
      const Eigen::MatrixXd A = Eigen::MatrixXd::NullaryExpr(Mt, Mt, [&] { return uni(rng); });
      Ws[i] = A * A.transpose() + 0.05 * Eigen::MatrixXd::Identity(Mt, Mt);
      xs[i].resize(Mt);
      for (Index j = 0; j < Mt; ++j) {
        up[i][j] = uni(rng);
        umin[i][j] = -0.2 - 0.8 * std::fabs(uni(rng));
        umax[i][j] = 0.2 + 0.8 * std::fabs(uni(rng));
        du[i][j] = 0.5 * std::fabs(uni(rng));
        vm[i][j] = trial % 5 == i ? 0.01 : 2.0 * std::fabs(uni(rng));  // sometimes infeasible: relaxed
        xs[i][j] = 3.0 * uni(rng);
      }
      last[i] = uni(rng);
    }
    for (Index j = 0; j < Mt; ++j)
      for (Index l = 0; l < Mt; ++l)
        for (int i = 0; i < 2; ++i) W(j * 2 + i, l * 2 + i) = Ws[i](j, l);
    // Time-major: entry j 2 + i of every array.
    double tu[6], tlo[6], thi[6], tdu[6], tvm[6];
    for (Index j = 0; j < Mt; ++j)
      for (int i = 0; i < 2; ++i) {
        tu[j * 2 + i] = up[i][j], tlo[j * 2 + i] = umin[i][j], thi[j * 2 + i] = umax[i][j];
        tdu[j * 2 + i] = du[i][j], tvm[j * 2 + i] = vm[i][j], x[j * 2 + i] = xs[i][j];
      }
    const auto J_of = [](const Eigen::MatrixXd& w) {
      Eigen::MatrixXd J(w.rows(), w.rows());
      ipilc::inverse_factor(Eigen::LLT<Eigen::MatrixXd>(w), J);
      return J;
    };
    const ipilc::Constraints<double> both{{tlo, nv}, {thi, nv}, {tdu, nv}, {tvm, nv}};
    ipilc::SampleQp<double, D, D> qp;
    qp.reserve(Mt, 2);
    const ipilc::QpOutcome o = qp.solve(ipilc::Limits<double>(both, 2), 0, Mt, tu, last, J_of(W), x);
    CHECK(o.solved);
    ran += o.iterations > 0;
    int most = 0;
    for (int i = 0; i < 2; ++i) {
      const ipilc::Constraints<double> one{{umin[i], Mt}, {umax[i], Mt}, {du[i], Mt}, {vm[i], Mt}};
      ipilc::SampleQp<double> siso;
      siso.reserve(Mt);
      const ipilc::QpOutcome oi = siso.solve(ipilc::Limits<double>(one), 0, Mt, up[i], last[i], J_of(Ws[i]), xs[i]);
      CHECK(oi.solved);
      most = std::max(most, int(oi.kept));
      for (Index j = 0; j < Mt; ++j)
        worst = std::fmax(worst, std::fabs(x[j * 2 + i] - xs[i][j]) / (1 + std::fabs(xs[i][j])));
    }
    CHECK(int(o.kept) == most);
    relaxed += most > 0;
  }
  std::printf("separable QPs: %d ran, %d relaxed, worst difference %.3g\n", ran, relaxed, worst);
  CHECK(worst <= 1e-10 && ran > 1000 && relaxed > 100);
}

int main() {
  separable_qp();
  decoupled_is_two_siso();
  {  // the stable case twice, each input bounded below its peak (1.24) by its own bounds (an
     // unstable plant's saturated loop diverges, and its runs part by their rounding)
    const double lo[2] = {-0.8, -0.9}, hi[2] = {0.8, 0.9}, du[2] = {0.5, 0.4};
    const ipilc::Constraints<double> b0{{lo, 1}, {hi, 1}, {du, 1}, {}}, b1{{lo + 1, 1}, {hi + 1, 1}, {du + 1, 1}, {}};
    const ipilc::Constraints<double> both{{lo, 2}, {hi, 2}, {du, 2}, {}};
    decoupled_is_two_siso(1, 1, &b0, &b1, &both, 1e-10);
  }
  wood_berry_input_bounds();
  wood_berry_fixed_equals_dynamic();
  wood_berry_loop();
  channel_rules();
  partial_loss();
  fixed_sizes_dynamic_channels();
  return report("test_mimo");
}
