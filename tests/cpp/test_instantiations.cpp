// The fixed-size <2,2,4,3>, the dynamic and the float instantiations give the same numbers on the
// paper's cases (double to 1e-12, float to float accuracy), and the step needs no per-sample solve.
#include <limits>
#include <random>
#include <vector>

#include "check.hpp"
#include "ipilc.hpp"
#include "ipilc/detail/paper_cases.hpp"

using ipilc::Index;

template <class Scalar, int n, int m, int N, int M>
std::vector<double> errors_of(const ipilc::PaperCase& pc, Scalar lambda0, Index K) {
  const auto model = ipilc::model_of<Scalar, n, m>(pc);
  const Index T = pc.T;
  Scalar values[4];
  const ipilc::Task<Scalar> task = ipilc::task_of(pc, values);
  std::vector<Scalar> y(T + 1), u(T), r(T + 1), e(K), yk(T + 1), uk(T), rk(T + 1);
  std::vector<Index> faults(K);
  ipilc::Batch<Scalar> batch(y.data(), u.data(), r.data(), T);
  ipilc::initial_reference(ipilc::InitialReference::linear, task, batch.r);
  ipilc::Controller<Scalar, n, m, N, M> ctl;
  const auto mode = lambda0 == 0 ? ipilc::ReferenceMode::fixed : ipilc::ReferenceMode::updating;
  CHECK(ctl.setup(model, ipilc::tuning_of<Scalar, N, M>(pc), task, batch, ipilc::Settings<Scalar>{mode, lambda0}) ==
        ipilc::Status::ok);
  ipilc::CarimaPlant<Scalar, n, m> plant(model);
  CHECK(ipilc::run(ctl, plant, K, ipilc::Record<Scalar>{e.data(), faults.data(), yk.data(), uk.data(), rk.data(), 1}) ==
        ipilc::Status::ok);
  return std::vector<double>(e.begin(), e.end());
}

// The warm start (SampleQp::Hint) orders the method's steps and nothing else: on random sample
// problems (1-3 moves, every kind of bound, feasible or relaxed), any hint, including a wrong one,
// gives the V of no hint (the optimum is unique) and the same relaxation.
void warm_start_is_only_an_order() {
  constexpr int D = ipilc::Dynamic;
  std::mt19937 rng(20261216);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  std::uniform_int_distribution<int> side(-1, 1);
  ipilc::SampleQp<double, 3> qp;
  qp.reserve(3);
  ipilc::SampleQp<double, 3>::Hint hint;
  hint.reserve(3);
  int hinted_runs = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    const Index Mt = 1 + trial % 3;
    Eigen::Matrix3d A;
    for (int i = 0; i < 9; ++i) A(i / 3, i % 3) = uni(rng);
    const Eigen::Matrix3d W = A * A.transpose() + 0.05 * Eigen::Matrix3d::Identity();
    Eigen::Matrix3d J = Eigen::Matrix3d::Zero();
    const Eigen::LLT<Eigen::MatrixXd> llt(W.topLeftCorner(Mt, Mt));
    J.topLeftCorner(Mt, Mt) = llt.matrixL().solve(Eigen::MatrixXd::Identity(Mt, Mt)).transpose();
    double up[3], umin[3], umax[3], du[3], vm[3];
    for (int j = 0; j < 3; ++j) {
      up[j] = uni(rng);
      umin[j] = -0.2 - 0.8 * std::fabs(uni(rng));
      umax[j] = 0.2 + 0.8 * std::fabs(uni(rng));
      du[j] = 0.5 * std::fabs(uni(rng));
      vm[j] = trial % 5 == 0 ? 0.01 : 2.0 * std::fabs(uni(rng));  // sometimes infeasible: relaxed
    }
    const ipilc::Constraints<double> c{{umin, 3}, {umax, 3}, {du, 3}, {vm, 3}};
    const ipilc::Limits<double> lim(c);
    Eigen::Matrix<double, D, 1, 0, 3, 1> xs(3), xh(3);
    for (int j = 0; j < 3; ++j) xs[j] = 3.0 * uni(rng);
    xh = xs;
    const double u_last = uni(rng);
    const ipilc::QpOutcome cold = qp.solve(lim, 0, Mt, up, u_last, J, xs);
    for (int j = 0; j < 3; ++j) {
      hint.box[j] = side(rng);
      hint.rate[j] = side(rng);
    }
    hint.t = 0;
    const ipilc::QpOutcome warm = qp.solve(lim, 0, Mt, up, u_last, J, xh, hint);
    hinted_runs += warm.iterations > 0;
    CHECK(cold.solved && warm.solved && cold.kept == warm.kept && cold.untouched == warm.untouched);
    for (Index j = 0; j < Mt; ++j) CHECK(close(xh[j], xs[j], 1e-10));
    // What it writes for the next sample: the active bounds on u(t+1..), which the optimum keeps.
    if (warm.iterations > 0) CHECK(hint.t == 1);
  }
  CHECK(hinted_runs > 1000);  // the method ran, with a hint, on most of them
}

// A link of the feasibility chain of zero width, made empty by one rounding: the rate bound from
// u(t-1,k) = c + v_max (the increment bound held there) meets the increment bound at t, whose
// u(t,k-1) = c - du_max (the rate bound held there in batch k-1). In exact arithmetic the only input
// is u(t-1,k) - du_max = u(t,k-1) + v_max; rounded, the interval is an ulp empty. Not a reason to
// relax v_max: kept, u(t,k) at that point to an ulp.
template <class Scalar>
void zero_width_link_is_not_relaxed(Scalar c) {
  const Scalar du = Scalar(0.25), vm = Scalar(0.1);
  const Scalar u_last = c + vm, up = c - du;
  CHECK(u_last - du > up + vm);  // empty as rounded
  const Scalar umin = -1, umax = 1;
  const ipilc::Constraints<Scalar> con{{&umin, 1}, {&umax, 1}, {&du, 1}, {&vm, 1}};
  ipilc::SampleQp<Scalar, 1> qp;
  qp.reserve(1);
  Eigen::Matrix<Scalar, ipilc::Dynamic, 1, 0, 1, 1> x(1);
  x[0] = Scalar(-0.05);  // V*: u below both ends
  const Eigen::Matrix<Scalar, 1, 1> J = Eigen::Matrix<Scalar, 1, 1>::Constant(Scalar(0.5));
  const ipilc::QpOutcome o = qp.solve(ipilc::Limits<Scalar>(con), 0, 1, &up, u_last, J, x);
  CHECK(o.solved && o.kept == ipilc::Kept::all);
  const Scalar u = qp.clamp(up + x[0]);
  const double ulp = 4 * std::numeric_limits<Scalar>::epsilon();
  CHECK(std::fabs(double(u) - double(up + vm)) <= ulp && std::fabs(double(u) - double(u_last - du)) <= ulp);
  CHECK(qp.fallback(ipilc::Limits<Scalar>(con), 0, up, u_last) == ipilc::Kept::all);
}

// A non-finite value written into the batch memory after a step is no applied input: the next step
// (or end_batch, after the last one) puts the command back and counts a fault, and the run goes on
// with finite inputs; the adaptive controller's estimator does not take it either.
template <class Ctl>
void nan_written_into_memory_is_a_fault(Ctl& ctl, std::vector<double>& u, Index T) {
  ipilc::CarimaPlant<double> plant(ipilc::model_of<double>(ipilc::paper_cases[1]));
  for (int k = 0; k < 3; ++k) {
    ctl.begin_batch();
    plant.reset();
    double command = 0;
    for (Index t = 0; t < T; ++t) {
      const double ut = ctl.step(plant.output(0));
      CHECK(std::isfinite(ut));
      if (t == 2 && k == 0) CHECK(u[1] == command);  // put back
      command = ut;
      plant.input(ut);
      if (k == 0 && (t == 1 || t == T - 1)) u[size_t(t)] = std::numeric_limits<double>::quiet_NaN();
    }
    CHECK(std::isfinite(ctl.end_batch(plant.output(0))));
    CHECK(ctl.faults() == (k == 0 ? 2 : 0));
    if (k == 0) CHECK(u[size_t(T - 1)] == command);
    for (double v : u) CHECK(std::isfinite(v));
  }
}

void nan_written_into_memory() {
  const ipilc::PaperCase& pc = ipilc::paper_cases[1];
  const Index T = pc.T;
  double values[4];
  const ipilc::Task<double> task = ipilc::task_of(pc, values);
  std::vector<double> y(T + 1), u(T), r(T + 1);
  ipilc::Batch<double> batch(y.data(), u.data(), r.data(), T);
  ipilc::initial_reference(ipilc::InitialReference::linear, task, batch.r);
  const std::vector<double> r0 = r;
  {
    ipilc::Controller<double, 2, 2, 4, 3> ctl;
    CHECK(ctl.setup(ipilc::model_of<double, 2, 2>(pc), ipilc::tuning_of<double, 4, 3>(pc), task, batch) ==
          ipilc::Status::ok);
    nan_written_into_memory_is_a_fault(ctl, u, T);
  }
  r = r0;
  {
    ipilc::Adaptive<double> ctl;
    CHECK(ctl.setup(ipilc::model_of<double>(pc), ipilc::tuning_of<double>(pc), task, batch) == ipilc::Status::ok);
    nan_written_into_memory_is_a_fault(ctl, u, T);
  }
}

// Degenerate sample QPs. (1) The order of choice meets a constraint dependent on the active ones
// before a worse violated one: the method must not return there (a 6-move problem
// with du_max = 0 and u_min = u_max at one move; the optimum, from Clarabel and the plain rule,
// has V_0 = 0.857032). (2) u(t,k-1) outside the amplitude range and v_max = 0.1: the increment
// bound cannot be met, whatever large finite du_max is given, so v_max is relaxed and u = u_max.
void degenerate_qp_cases() {
  constexpr int D = ipilc::Dynamic;
  {
    const double inf = std::numeric_limits<double>::infinity();
    const double Wv[36] = {1.9686255595855435,   -0.31663522782184494, -1.0539587753306918,  -0.20591141772478144,
                           -0.1565485959238031,  1.4048295212507287,   -0.31663522782184494, 1.6300710112760555,
                           -0.86074635205047723, -0.95193489382600294, 0.46285207092703451,  -0.5133801089364507,
                           -1.0539587753306918,  -0.86074635205047723, 2.5588464486272429,   0.74456094116757732,
                           1.0067951441670018,   -1.0966821342382354,  -0.20591141772478144, -0.95193489382600294,
                           0.74456094116757732,  1.1182902200380538,   0.43779132734114878,  -0.34432985283036099,
                           -0.1565485959238031,  0.46285207092703451,  1.0067951441670018,   0.43779132734114878,
                           2.2828333549684752,   -1.1715084874079569,  1.4048295212507287,   -0.5133801089364507,
                           -1.0966821342382354,  -0.34432985283036099, -1.1715084874079569,  1.7597727368880884};
    const double xs[6] = {8.7647810752045725,  -1.0241922102566214, 7.5853887961574546,
                          -3.0781262995334178, 4.2280241701842343,  -4.6607565794261241};
    const double up[6] = {-0.76177549763775743, -0.34176631515727618, 0.87282759360897688,
                          -0.76554860414505022, 0.16972561794784302,  0.96092391730528681};
    const double umin = -0.90474347566379465;
    const double umax[6] = {
        inf, 0.92133868180418577, 0.68397708896123199, 0.26982581331222999, -0.90474347566379465, 0.44203866487042237};
    const double du[6] = {1, 0.05, 0.05, 1, 0, 0}, vm[6] = {inf, 0, 0.1, 0.1, 0, 0.01};
    const ipilc::Constraints<double> c{{&umin, 1}, {umax, 6}, {du, 6}, {vm, 6}};
    const Eigen::MatrixXd W = Eigen::Map<const Eigen::MatrixXd>(Wv, 6, 6);
    const Eigen::MatrixXd J =
        Eigen::LLT<Eigen::MatrixXd>(W).matrixL().solve(Eigen::MatrixXd::Identity(6, 6)).transpose();
    ipilc::SampleQp<double> qp;
    qp.reserve(6);
    Eigen::VectorXd x = Eigen::Map<const Eigen::VectorXd>(xs, 6);
    const ipilc::QpOutcome o = qp.solve(ipilc::Limits<double>(c), 0, 6, up, -0.82465937168540338, J, x);
    CHECK(o.solved && close(x[0], 0.857032021975, 1e-9));
    CHECK(std::fabs((up[1] + x[1]) - (up[0] + x[0])) <= 0.05 * (1 + 1e-12));
  }
  for (const double du : {std::numeric_limits<double>::infinity(), 1e9, 1e20, std::numeric_limits<double>::max()}) {
    const double umin = -1, umax = 1, vm = 0.1, up = 1.5;
    const ipilc::Constraints<double> c{{&umin, 1}, {&umax, 1}, {&du, 1}, {&vm, 1}};
    ipilc::SampleQp<double, D> qp;
    qp.reserve(1);
    Eigen::VectorXd x = Eigen::VectorXd::Constant(1, -0.2);
    const ipilc::QpOutcome o = qp.solve(ipilc::Limits<double>(c), 5, 1, &up, 1.0, Eigen::MatrixXd::Identity(1, 1), x);
    CHECK(o.solved && o.kept != ipilc::Kept::all && qp.clamp(up + x[0]) == 1.0);
    CHECK(qp.fallback(ipilc::Limits<double>(c), 5, up, 1.0) != ipilc::Kept::all && qp.clamp(up) == 1.0);
  }
}

// Controller::expect: the order of the calls, as the core rules on it, through a batch, an abort
// and a failed setup; the calls keep working out of order.
void call_order() {
  using ipilc::Call;
  using ipilc::Status;
  const ipilc::PaperCase& pc = ipilc::paper_cases[1];
  const Index T = pc.T;
  double values[4];
  const ipilc::Task<double> task = ipilc::task_of(pc, values);
  std::vector<double> y(T + 1), u(T), r(T + 1), undo(3 * T + 2);
  ipilc::Batch<double> batch(y.data(), u.data(), r.data(), T, undo.data());
  ipilc::initial_reference(ipilc::InitialReference::linear, task, batch.r);
  ipilc::Controller<double> ctl;
  CHECK(ctl.expect(Call::begin) == Status::not_ready && ctl.expect(Call::step) == Status::not_ready);
  CHECK(ctl.setup(ipilc::model_of<double>(pc), ipilc::tuning_of<double>(pc), task, batch) == Status::ok);
  CHECK(!ctl.open() && ctl.expect(Call::begin) == Status::ok && ctl.expect(Call::between) == Status::ok);
  CHECK(ctl.expect(Call::step) == Status::no_batch && ctl.expect(Call::end) == Status::no_batch);
  CHECK(ctl.expect(Call::applied) == Status::applied);
  ctl.begin_batch();
  CHECK(ctl.open() && ctl.expect(Call::begin) == Status::batch_open && ctl.expect(Call::between) == Status::batch_open);
  CHECK(ctl.expect(Call::step) == Status::ok && ctl.expect(Call::applied) == Status::applied);
  CHECK(ctl.expect(Call::end) == Status::batch_incomplete);
  ctl.step(0.0);
  CHECK(ctl.expect(Call::applied) == Status::ok);
  CHECK(ctl.abort_batch() == Status::ok && !ctl.open() && ctl.expect(Call::begin) == Status::ok);
  ctl.begin_batch();
  for (Index t = 0; t < T; ++t) ctl.step(0.0);
  CHECK(ctl.expect(Call::step) == Status::batch_over && ctl.expect(Call::end) == Status::ok);
  CHECK(ctl.step(0.0) == 0.0);  // out of order: safe, and nothing changes
  CHECK(std::isfinite(ctl.end_batch(0.0)) && !ctl.open());
  CHECK(ctl.expect(Call::end) == Status::no_batch && ctl.expect(Call::begin) == Status::ok);
  CHECK(std::isnan(ctl.end_batch(0.0)));
  CHECK(ctl.applied(0.0) == Status::applied);  // after the end: no step of this batch to report
  // Stepped into without begin_batch (after an abort, where step() works at once): open all the same.
  ctl.begin_batch();
  ctl.step(0.0);
  CHECK(ctl.abort_batch() == Status::ok && !ctl.open());
  ctl.step(0.0);
  CHECK(ctl.open() && ctl.expect(Call::begin) == Status::batch_open && ctl.expect(Call::applied) == Status::ok);
  CHECK(ctl.abort_batch() == Status::ok);
  // Why begin_batch during a batch is out of order: it undoes nothing, so the half batch stays in the
  // memory and the next batch differs from the one after an abort.
  std::vector<double> y2(T + 1), u2(T), r2(T + 1), undo2(3 * T + 2);
  ipilc::Batch<double> batch2(y2.data(), u2.data(), r2.data(), T, undo2.data());
  std::copy(r.begin(), r.end(), r2.begin());
  ipilc::Controller<double> twin;
  CHECK(twin.setup(ipilc::model_of<double>(pc), ipilc::tuning_of<double>(pc), task, batch2) == Status::ok);
  std::copy(y.begin(), y.end(), y2.begin());
  std::copy(u.begin(), u.end(), u2.begin());
  std::copy(r.begin(), r.end(), r2.begin());
  ipilc::CarimaPlant<double> plant(ipilc::model_of<double>(pc)), plant2(ipilc::model_of<double>(pc));
  ctl.begin_batch();
  twin.begin_batch();
  for (Index t = 0; t < 40; ++t) {
    plant.input(ctl.step(plant.output(0.0)));
    plant2.input(twin.step(plant2.output(0.0)));
  }
  CHECK(ctl.abort_batch() == Status::ok);
  twin.begin_batch();  // out of order: expect(Call::begin) said batch_open
  plant.reset();
  plant2.reset();
  bool differ = false;
  ctl.begin_batch();
  for (Index t = 0; t < T; ++t) {
    const double ua = ctl.step(plant.output(0.0)), ub = twin.step(plant2.output(0.0));
    differ |= ua != ub;
    plant.input(ua);
    plant2.input(ub);
  }
  CHECK(differ);
}

// setup_cost (cost.hpp) counts what Gains::compute allocates with dynamic sizes, with and without
// the constrained step's full gains, for horizons capped by T and not; its work grows as N^3 M / 3.
void setup_cost_counts_the_gains() {
  ipilc::Carima<double> model;
  model.a = Eigen::VectorXd::Constant(2, -0.4);
  model.b = Eigen::VectorXd::Constant(3, 0.5);
  for (const Index T : {Index(5), Index(40)})
    for (const bool full : {false, true}) {
      const ipilc::Tuning<double> tuning{Eigen::MatrixXd::Identity(12, 12), Eigen::MatrixXd::Identity(4, 4)};
      ipilc::Gains<double, ipilc::Dynamic, ipilc::Dynamic, ipilc::Dynamic, ipilc::Dynamic, true> g;
      CHECK(g.compute(model, tuning, T, full) == ipilc::Status::ok);
      const double allocated = double(g.g.size() + g.k.size() + g.cy.size() + g.cv.size() + g.full.k.size() +
                                      g.full.cy.size() + g.full.cv.size() + g.full.J.size());
      CHECK(ipilc::setup_cost(2, 3, 12, 4, T, full).values == allocated);
    }
  const double big = ipilc::setup_cost(1, 1, 1000, 100, 1000, true).work;
  CHECK(big > 1e9 * 100 / 3 && big < 2e9 * 100 / 3);  // sum_h h^2 M_t and the lower terms
  CHECK(ipilc::step_cost(2, 2, 4, 3, false) == 7.0);  // N + n + m - 1 multiply-adds of eq. (23)
}

int main() {
  setup_cost_counts_the_gains();
  call_order();
  degenerate_qp_cases();
  nan_written_into_memory();
  zero_width_link_is_not_relaxed<float>(0.6070929765701294f);
  zero_width_link_is_not_relaxed<double>(0.36533882714320903);
  warm_start_is_only_an_order();
  constexpr int D = ipilc::Dynamic;
  for (const ipilc::PaperCase& pc : ipilc::paper_cases) {
    for (double lambda0 : {pc.lambda0, 0.0}) {
      const auto fixed = errors_of<double, 2, 2, 4, 3>(pc, lambda0, 30);
      const auto dyn = errors_of<double, D, D, D, D>(pc, lambda0, 30);
      const auto fl = errors_of<float, 2, 2, 4, 3>(pc, float(lambda0), 30);
      for (size_t k = 0; k < fixed.size(); ++k) {
        CHECK(close(fixed[k], dyn[k], 1e-12));
        // E_p is a sum of squares: float carries about 1e-7 of each output, hence of sqrt(E_p)
        // relative to the output scale (|y| <= 12 here).
        CHECK(std::fabs(std::sqrt(fl[k]) - std::sqrt(fixed[k])) <= 1e-4);
      }
      CHECK(fixed.back() < 1e-5 * fixed.front());
    }
  }
  // A sample on the edge of its bounds (captured from a closed loop of the stable case, t = 64):
  // rate and increment both tight at j = 1, the next constraint dependent on the active ones. The
  // QP reaches the optimum (the oracle's, Clarabel with an exact KKT polish) and says so.
  {
    double up[3] = {-0.19842043064359849, -0.087740357487891968, -0.064520399804563283};
    double umin[3] = {-1.1061291358508643, -1.7196510898310031, -0.64001898982687622};
    double umax[3] = {0.40768437524848367, 0.39268853710811125, 1.1524018982718376};
    double du[3] = {0.14849960691537067, 0.073077062803752826, 0.082490202933607162};
    double vm[3] = {0.13327868280425964, 0.009598116631079491, 0.10139326974166567};
    Eigen::Matrix3d J;
    J << 0.11667213580121819, -0.25842958114673331, 0.14107765617740325, 0, 0.33557018303123104, -0.45924583171258765,
        0, 0, 0.4880598628814739;
    const ipilc::Constraints<double> c{{umin, 3}, {umax, 3}, {du, 3}, {vm, 3}};
    ipilc::SampleQp<double, 3> qp;
    qp.reserve(3);
    Eigen::Matrix<double, D, 1, 0, 3, 1> x(3);
    x << -1.0949242559634655, 2.1336223067069375, -1.1756276994920587;
    const ipilc::QpOutcome o = qp.solve(ipilc::Limits<double>(c), 0, 3, up, -0.31891514383809488, J, x);
    CHECK(o.solved && o.kept == ipilc::Kept::all);
    CHECK(close(x[0], 0.0280048937208744, 1e-12) && close(x[1], -0.00959811663108, 1e-12) &&
          close(x[2], 0.0496721286190, 1e-11));
  }
  // Checks report faults instead of throwing.
  ipilc::Carima<double> bad{Eigen::VectorXd::Constant(2, 1.0), Eigen::VectorXd::Zero(2)};
  CHECK(bad.check() == ipilc::Status::b_all_zero);
  ipilc::Tuning<double> notspd{-Eigen::MatrixXd::Identity(3, 3), Eigen::MatrixXd::Identity(2, 2)};
  ipilc::Carima<double> good{Eigen::VectorXd::Constant(2, 0.1), Eigen::VectorXd::Constant(1, 1.0)};
  ipilc::Gains<double> g;
  CHECK(g.compute(good, notspd) == ipilc::Status::q_not_spd);
  // A dead-time model whose horizon never sees the input: reported.
  ipilc::Carima<double> delayed{Eigen::VectorXd::Constant(1, -0.5), Eigen::Vector3d(0.0, 0.0, 1.0)};
  ipilc::Tuning<double> short_horizon{Eigen::MatrixXd::Identity(2, 2), Eigen::MatrixXd::Identity(1, 1)};
  CHECK(g.compute(delayed, short_horizon) == ipilc::Status::delay);
  // The one setup refuses what a caller skipping checks would otherwise run: lambda0 = 0.3
  // (diverges), times outside the batch (a buffer overflow), unpinned targets are pinned. A
  // controller that is not set up views no memory: it returns 0 and NaN and writes nothing.
  const int times[] = {3};
  const double target[] = {2.0};
  double y[6] = {}, u[5] = {1, 2, 3, 4, 5}, r[6] = {0, 1, 2, 3, 4, 5};
  const ipilc::Batch<double> batch(y, u, r, 5);
  const ipilc::Task<double> task{times, target, 1, 5};
  const ipilc::Tuning<double> tuning{Eigen::MatrixXd::Identity(2, 2), Eigen::MatrixXd::Identity(1, 1)};
  ipilc::Controller<double> ctl;
  CHECK(ctl.status() == ipilc::Status::not_ready);
  CHECK(ctl.setup(good, tuning, task, batch, {ipilc::ReferenceMode::updating, 0.3}) == ipilc::Status::lambda0);
  CHECK(ctl.setup(good, tuning, task, batch, {ipilc::ReferenceMode::updating, 0.0}) == ipilc::Status::lambda0);
  const int outside[] = {6};
  CHECK(ctl.setup(good, tuning, ipilc::Task<double>{outside, target, 1, 5}, batch) == ipilc::Status::times);
  CHECK(ctl.setup(good, tuning, ipilc::Task<double>{times, target, 1, 6}, batch) == ipilc::Status::batch_size);
  ctl.begin_batch();
  for (int t = 0; t < 5; ++t) CHECK(ctl.step(0.1 * t) == 0.0);
  CHECK(std::isnan(ctl.end_batch(1.0)));
  CHECK(u[0] == 1 && y[3] == 0 && r[3] == 3);  // untouched
  // Starting from the memory as the caller left it (a recorded batch): it is checked.
  y[2] = std::numeric_limits<double>::quiet_NaN();
  CHECK(ctl.setup(good, tuning, task, batch, {ipilc::ReferenceMode::fixed, 0.3, ipilc::Start::memory}) ==
        ipilc::Status::memory);
  y[2] = 1e200;  // finite, but E_p could overflow
  CHECK(ctl.setup(good, tuning, task, batch, {ipilc::ReferenceMode::fixed, 0.3, ipilc::Start::memory}) ==
        ipilc::Status::memory);
  y[2] = 0.5;
  u[4] = std::numeric_limits<double>::infinity();
  CHECK(ctl.setup(good, tuning, task, batch, {ipilc::ReferenceMode::fixed, 0.3, ipilc::Start::memory}) ==
        ipilc::Status::memory);
  u[4] = 5;
  CHECK(ctl.setup(good, tuning, task, batch, {ipilc::ReferenceMode::fixed, 0.3, ipilc::Start::memory}) ==
        ipilc::Status::ok);
  CHECK(y[2] == 0.5 && u[0] == 1);  // kept
  // From rest (the default), setup writes iteration 0 itself: y = u = 0.
  CHECK(ctl.setup(good, tuning, task, batch, {ipilc::ReferenceMode::fixed, 0.3}) == ipilc::Status::ok);
  CHECK(y[2] == 0 && u[0] == 0);
  CHECK(r[3] == 2.0);  // the target, pinned
  // E_p is measured against the task's targets, not against r.
  r[3] = 7.0;
  ctl.begin_batch();
  for (int t = 0; t < 5; ++t) ctl.step(t == 3 ? 1.5 : 0.0);
  CHECK(ctl.end_batch(0.0) == 0.25);
  // A measurement beyond signal_limit (E_p could overflow) is lost, as a NaN is: counted, y(t,k-1) kept.
  ctl.begin_batch();
  for (int t = 0; t < 5; ++t) ctl.step(t == 3 ? 2 * ipilc::signal_limit<double>(1) : 0.0);
  CHECK(std::isnan(ctl.end_batch(0.0)) && ctl.faults() == 1 && y[3] == 1.5);
  // Horizons beyond T cost nothing: the dynamic gains hold min(N, T) columns.
  ipilc::Gains<double> capped;
  const ipilc::Tuning<double> long_horizon{Eigen::MatrixXd::Identity(800, 800), Eigen::MatrixXd::Identity(3, 3)};
  CHECK(capped.compute(good, long_horizon, 100) == ipilc::Status::ok);
  CHECK(capped.k.rows() == 100 && capped.k.cols() == 100);
  ipilc::Gains<double> full;  // the same columns as with every horizon length computed
  CHECK(full.compute(good, long_horizon, 800) == ipilc::Status::ok);
  CHECK(capped.k == full.k.topLeftCorner(100, 100) && capped.cy == full.cy.leftCols(100) &&
        capped.cv == full.cv.leftCols(100) && capped.g == full.g.head(100));
  // Overflowing gains are named as such (Q = 1e300: G'QG + S is inf).
  const ipilc::Tuning<double> huge{1e300 * Eigen::MatrixXd::Identity(4, 4), Eigen::MatrixXd::Identity(3, 3)};
  ipilc::Carima<double> big_gain{Eigen::VectorXd::Constant(1, -0.5), Eigen::VectorXd::Constant(1, 1e5)};
  CHECK(g.compute(big_gain, huge) == ipilc::Status::gains_overflow);
  return report("test_instantiations");
}
