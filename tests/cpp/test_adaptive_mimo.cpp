// The multivariable adaptive model (adaptive.hpp): the MISO rows' RLS on noise-free data of random
// 2x2 and 3x2 CARIMA models equals an independent batch least-squares solve and recovers the
// model; a 1x1 Adaptive is the SISO one bit for bit; Adaptive without RlsSettings is the MIMO
// Controller bit for bit; its step and end_batch allocate nothing at fixed sizes; a lost output
// teaches nothing; and on the Wood-Berry column with every channel's gain 20 % off, the adapted
// model's E_p ends below the fixed model's (firmware_sim's WoodBerryRun gives the same numbers).
#include "no_malloc.hpp"  // first: before Eigen

#include <Eigen/QR>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "check.hpp"
#include "heap_count.hpp"
#include "ipilc.hpp"
#include "ipilc/detail/paper_cases.hpp"
#include "ipilc/detail/wood_berry.hpp"
#include "mimo.hpp"

using ipilc::Index;
constexpr int D = ipilc::Dynamic;

// A random stable-looking CARIMA model of orders n = m = 2, p outputs, q inputs: small A blocks,
// B of order one.
ipilc::Carima<double, D, D, D, D> random_model(Index p, Index q, std::mt19937_64& gen) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  ipilc::Carima<double, D, D, D, D> model;
  model.a.resize(2 * p, p);
  model.b.resize(2 * p, q);
  for (Index i = 0; i < model.a.size(); ++i) model.a.data()[i] = 0.25 * u(gen);
  for (Index i = 0; i < model.b.size(); ++i) model.b.data()[i] = u(gen);
  return model;
}

// (a) Batches of random inputs into the plant; the increments of consecutive batches fed to the RLS
// in Adaptive's order (sample dy(t), then input v(t)). The same equations, stacked, solved by
// colPivHouseholderQr: with the RLS prior as extra rows (P(0)^-1/2 (theta - theta0) = 0) the
// solve is what RLS computes, exactly but for rounding; without it, the plain least squares, which
// on noise-free data is the model itself.
template <class Rls, class Model>
void rls_equals_least_squares(const ipilc::Carima<double, D, D, D, D>& truth, std::mt19937_64& gen) {
  const Index p = truth.outputs(), q = truth.inputs(), T = 40, K = 8, n = 2, m = 2, np = n * p + m * q;
  ipilc::CarimaPlant<double, D, D, D, D> plant(truth);
  Model start{truth.a, truth.b};  // the estimator starts from a wrong model
  start.a.array() += 0.1;
  start.b.array() -= 0.2;
  const double c = 1e8;  // a weak prior: after these samples its pull is below 1e-8
  Rls rls;
  rls.reset(start, c);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::vector<double> y_prev((T + 1) * p, 0.0), u_prev(T * q, 0.0), y((T + 1) * p), u(T * q);
  Eigen::MatrixXd Phi((K * (T + 1)) + np, np), Y((K * (T + 1)) + np, p);
  Index row = 0;
  ipilc::RlsSettings<double> s;
  s.initial_covariance = c;
  for (Index k = 0; k < K; ++k) {
    for (Index i = 0; i < T * q; ++i) u[size_t(i)] = noise(gen);
    plant.reset();
    rls.begin();
    for (Index t = 0; t <= T; ++t) {
      plant.output(nullptr, y.data() + t * p);
      double dy[3], v[2];
      for (Index j = 0; j < p; ++j) dy[j] = y[size_t(t * p + j)] - y_prev[size_t(t * p + j)];
      // The regressor of dy(t): -dy(t-1..t-n), v(t-1..t-m), zero before t = 0.
      for (Index i = 0; i < n; ++i)
        for (Index c2 = 0; c2 < p; ++c2)
          Phi(row, i * p + c2) =
              t - 1 - i >= 0 ? -(y[size_t((t - 1 - i) * p + c2)] - y_prev[size_t((t - 1 - i) * p + c2)]) : 0.0;
      for (Index l = 0; l < m; ++l)
        for (Index c2 = 0; c2 < q; ++c2)
          Phi(row, n * p + l * q + c2) =
              t - 1 - l >= 0 ? u[size_t((t - 1 - l) * q + c2)] - u_prev[size_t((t - 1 - l) * q + c2)] : 0.0;
      for (Index j = 0; j < p; ++j) Y(row, j) = dy[j];
      ++row;
      rls.sample(dy);
      if (t == T) break;
      for (Index i = 0; i < q; ++i) v[i] = u[size_t(t * q + i)] - u_prev[size_t(t * q + i)];
      rls.input(v);
      plant.input(u.data() + t * q);
    }
    CHECK(rls.end(s));
    y_prev = y;
    u_prev = u;
  }
  // theta_j = row j of [A_1 .. A_n, B_1 .. B_m].
  Eigen::MatrixXd theta0(np, p), truth_theta(np, p);
  for (Index j = 0; j < p; ++j) {
    for (Index i = 0; i < n; ++i)
      for (Index c2 = 0; c2 < p; ++c2) {
        theta0(i * p + c2, j) = start.a(i * p + j, c2);
        truth_theta(i * p + c2, j) = truth.a(i * p + j, c2);
      }
    for (Index l = 0; l < m; ++l)
      for (Index c2 = 0; c2 < q; ++c2) {
        theta0(n * p + l * q + c2, j) = start.b(l * p + j, c2);
        truth_theta(n * p + l * q + c2, j) = truth.b(l * p + j, c2);
      }
  }
  const Eigen::MatrixXd plain = Phi.topRows(row).colPivHouseholderQr().solve(Y.topRows(row));
  Phi.bottomRows(np) = Eigen::MatrixXd::Identity(np, np) / std::sqrt(c);
  Y.bottomRows(np) = theta0 / std::sqrt(c);
  const Eigen::MatrixXd prior = Phi.colPivHouseholderQr().solve(Y);
  const Eigen::MatrixXd theta = rls.theta();
  std::printf("%dx%d: |RLS - prior LS| %.2g, |LS - model| %.2g, |RLS - model| %.2g\n", int(p), int(q),
              (theta - prior).cwiseAbs().maxCoeff(), (plain - truth_theta).cwiseAbs().maxCoeff(),
              (theta - truth_theta).cwiseAbs().maxCoeff());
  CHECK((theta - prior).cwiseAbs().maxCoeff() <= 1e-10);        // RLS is that solve, to rounding
  CHECK((plain - truth_theta).cwiseAbs().maxCoeff() <= 1e-10);  // noise-free: the model's rows
  CHECK((theta - truth_theta).cwiseAbs().maxCoeff() <= 1e-8);   // and RLS recovers them
  // model() puts the rows back into the stacked blocks.
  const auto est = rls.model();
  CHECK((Eigen::MatrixXd(est.a) - truth.a).cwiseAbs().maxCoeff() <= 1e-8);
  CHECK((Eigen::MatrixXd(est.b) - truth.b).cwiseAbs().maxCoeff() <= 1e-8);
  // One P for every output: symmetric, as P(0).
  CHECK(rls.covariance() == rls.covariance().transpose());
}

void miso_rows() {
  std::mt19937_64 gen(24);
  const auto m22 = random_model(2, 2, gen);
  rls_equals_least_squares<ipilc::Rls<double, 2, 2, 2, 2>, ipilc::Carima<double, 2, 2, 2, 2>>(m22, gen);
  rls_equals_least_squares<ipilc::Rls<double, D, D, D, D>, ipilc::Carima<double, D, D, D, D>>(m22, gen);
  const auto m32 = random_model(3, 2, gen);
  rls_equals_least_squares<ipilc::Rls<double, 2, 2, 3, 2>, ipilc::Carima<double, 2, 2, 3, 2>>(m32, gen);
  rls_equals_least_squares<ipilc::Rls<double, D, D, D, D>, ipilc::Carima<double, D, D, D, D>>(m32, gen);
}

// (b) Paper case 2 with a wrong b (the plant's 0.4, 0.9): the SISO Adaptive (step(y), scalars) and
// the 1x1 instantiations with dynamic channels (the multivariable code at ny = nu = 1) and with fixed
// ones through the pointer interface give the same E_p, inputs, estimates and models, bit for bit.
template <class A>
std::vector<double> case2_adaptive(bool pointers, std::vector<double>& u_out, std::vector<double>& theta_out) {
  const ipilc::PaperCase& pc = ipilc::paper_cases[1];
  double values[4];
  const ipilc::Task<double> task = ipilc::task_of(pc, values);
  const auto m0 = ipilc::model_of<double>(pc);
  const auto t0 = ipilc::tuning_of<double>(pc);
  typename A::Model model{m0.a, m0.b};
  typename A::TuningT tuning{t0.Q, t0.S};
  ipilc::Carima<double> real = m0;
  real.b << 0.4, 0.9;
  ipilc::CarimaPlant<double> plant(real);
  const ipilc::RlsSettings<double> rls{0.95, 1e4, 1e-9};
  std::vector<double> y(101), u(100), r(101), e;
  ipilc::Batch<double> batch(y.data(), u.data(), r.data(), 100);
  ipilc::initial_reference(ipilc::InitialReference::smooth, task, batch.r);
  A ctl;
  CHECK(ctl.setup(model, tuning, task, batch, {}, nullptr, &rls) == ipilc::Status::ok);
  for (int k = 0; k < 25; ++k) {
    ctl.begin_batch();
    plant.reset();
    for (int t = 0; t < 100; ++t) {
      double yt = plant.output(0.0), ut = 0;
      if (k == 5 && t == 30) yt = std::numeric_limits<double>::quiet_NaN();  // a fault: batches 6, 7 not learnt from
      if constexpr (A::siso) {
        if (!pointers) ut = ctl.step(yt);
      }
      if (pointers) ctl.step(&yt, &ut);
      if (k == 8 && t == 10) {  // an applied input reported: the estimator takes it
        ut *= 0.5;
        CHECK(ctl.applied(&ut) == ipilc::Status::ok);
      }
      plant.input(ut);
    }
    double yT = plant.output(0.0);
    e.push_back(ctl.end_batch(&yT));
  }
  CHECK(ctl.faulty() == 2);
  u_out = u;
  theta_out.assign(ctl.estimator().theta().data(), ctl.estimator().theta().data() + ctl.estimator().theta().size());
  return e;
}

void one_by_one_is_siso() {
  std::vector<double> u1, u2, u3, th1, th2, th3;
  const auto siso = case2_adaptive<ipilc::Adaptive<double>>(false, u1, th1);
  const auto dyn = case2_adaptive<ipilc::Adaptive<double, D, D, D, D, ipilc::NoLimiter, D, D>>(true, u2, th2);
  const auto ptr = case2_adaptive<ipilc::Adaptive<double, 2, 2, 4, 3, ipilc::NoLimiter, 1, 1>>(true, u3, th3);
  CHECK(siso == dyn && u1 == u2 && th1 == th2);
  CHECK(siso == ptr && u1 == u3 && th1 == th3);
  CHECK(siso.back() < 1e-6 * siso.front());  // and it learns the plant
}

// Wood-Berry runs at the named case's fixed sizes through ipilc::run: E_p of each batch, the last
// batch's u, and the model after the run. gains: the plant's channel gains times these.
struct WbResult {
  std::vector<double> errors, u;
  ipilc::Carima<double, ipilc::WoodBerry::n1, ipilc::WoodBerry::m1, 2, 2> model;
  Index unexcited = 0, rejected = 0, faulty = 0;
};

template <class Ctl>
WbResult wood_berry(Ctl& ctl, const double (*gains)[2], const ipilc::RlsSettings<double>* rls, Index K,
                    bool no_heap = false, const typename Ctl::Model* model = nullptr) {
  using WB = ipilc::WoodBerry;
  using Loop = ipilc::WoodBerryLoop<double>;
  constexpr int T = WB::T;
  double values[WB::s];
  const auto task = ipilc::wood_berry_task<double>(values);
  std::vector<double> y(2 * (T + 1)), u(2 * T), r(2 * (T + 1));
  ipilc::Batch<double> batch(y.data(), u.data(), r.data(), T, ipilc::Channels{2, 2});
  ipilc::initial_reference(ipilc::InitialReference::smooth, task, batch.r);
  ipilc::Status s;
  if constexpr (std::is_same_v<Ctl, Loop::Ctl>)
    s = ctl.setup(Loop::model(), Loop::tuning(), task, batch, Loop::settings());
  else
    s = ctl.setup(model ? *model : Loop::model(), Loop::tuning(), task, batch, Loop::settings(), nullptr, rls);
  CHECK(s == ipilc::Status::ok);
  Loop::Plant plant(ipilc::wood_berry_model<double, WB::n, WB::m, 2, 2>(gains));
  WbResult out;
  out.errors.resize(size_t(K));
  std::vector<Index> faults{std::vector<Index>(size_t(K))};
  const ipilc::Record<double> rec{out.errors.data(), faults.data(), nullptr, nullptr, nullptr, 0};
  const int failures = eigen_assert_failures;
  const long news = heap_news;
  if (no_heap) Eigen::internal::set_is_malloc_allowed(false);
  CHECK(ipilc::run(ctl, plant, K, rec) == ipilc::Status::ok);
  if (no_heap) {
    Eigen::internal::set_is_malloc_allowed(true);
    CHECK(eigen_assert_failures == failures);  // Eigen's malloc guard never fired
    CHECK(heap_news == news);                  // nor did operator new
  }
  out.u = u;
  if constexpr (!std::is_same_v<Ctl, Loop::Ctl>) {
    out.model = ctl.model();
    out.unexcited = ctl.unexcited();
    out.rejected = ctl.rejected();
    out.faulty = ctl.faulty();
  }
  return out;
}

using WbAdaptive = ipilc::Adaptive<double, ipilc::WoodBerry::n1, ipilc::WoodBerry::m1, ipilc::WoodBerry::N,
                                   ipilc::WoodBerry::M, ipilc::NoLimiter, 2, 2>;

// (e) Without RlsSettings, Adaptive is the Controller: the same E_p and inputs, bit for bit, on the
// nominal column and on a perturbed one; (c) with them, the run allocates nothing after setup.
void without_rls_is_the_controller() {
  static ipilc::WoodBerryLoop<double>::Ctl ctl;  // static: large fixed-size members
  static WbAdaptive plain, adaptive;
  const double skew[2][2] = {{1 / 1.2, 1 / 0.8}, {1 / 0.8, 1 / 1.2}};
  for (const double(*g)[2] : {static_cast<const double(*)[2]>(nullptr), skew}) {
    const WbResult a = wood_berry(ctl, g, nullptr, 20), b = wood_berry(plain, g, nullptr, 20);
    CHECK(a.errors == b.errors && a.u == b.u);
  }
  const ipilc::RlsSettings<double> rls{};
  const WbResult c = wood_berry(adaptive, skew, &rls, 20, /*no_heap=*/true);
  CHECK(c.errors.back() < c.errors.front());
}

// A lost output (y2 at t = 30 of batch 4): batches 4 and 5 teach nothing (their staged samples are
// undone), every other batch is learnt from; the estimate after batch 5 is the one after batch 3.
void lost_output_teaches_nothing() {
  using WB = ipilc::WoodBerry;
  using Loop = ipilc::WoodBerryLoop<double>;
  constexpr int T = WB::T;
  static WbAdaptive ctl;
  double values[WB::s];
  const auto task = ipilc::wood_berry_task<double>(values);
  std::vector<double> y(2 * (T + 1)), u(2 * T), r(2 * (T + 1));
  ipilc::Batch<double> batch(y.data(), u.data(), r.data(), T, ipilc::Channels{2, 2});
  ipilc::initial_reference(ipilc::InitialReference::smooth, task, batch.r);
  const ipilc::RlsSettings<double> rls{};
  CHECK(ctl.setup(Loop::model(), Loop::tuning(), task, batch, Loop::settings(), nullptr, &rls) == ipilc::Status::ok);
  const double g[2][2] = {{0.8, 0.8}, {0.8, 0.8}};
  Loop::Plant plant(ipilc::wood_berry_model<double, WB::n, WB::m, 2, 2>(g));
  WbAdaptive::Estimator::Theta after3;
  for (int k = 1; k <= 7; ++k) {
    ctl.begin_batch();
    plant.reset();
    double yt[2], ut[2];
    for (Index t = 0; t < T; ++t) {
      plant.output(nullptr, yt);
      if (k == 4 && t == 30) yt[1] = std::numeric_limits<double>::quiet_NaN();
      ctl.step(yt, ut);
      plant.input(ut);
    }
    plant.output(nullptr, yt);
    ctl.end_batch(yt);
    if (k == 3) after3 = ctl.estimator().theta();
    if (k == 5) CHECK(ctl.estimator().theta() == after3 && ctl.faulty() == 2);
  }
  CHECK(ctl.faulty() == 2 && ctl.unexcited() == 0 && ctl.rejected() == 0);
  CHECK(!(ctl.estimator().theta() == after3));  // batches 6, 7 are learnt from again
}

// (d) Wood-Berry, every channel's gain 20 % off: the model's gains 1.2 times the plant's on the
// diagonal and 0.8 times off it (the plant's K_jj / 1.2 and K_ji / 0.8), the sign pattern that
// hurts the first-order model most (the plant's gain matrix nearly singular: E_p(1) 6.4 against
// 0.08 on the nominal column). The adapted model (RLS of every row of A_1, B_1..B_8) has the lower
// E_p from batch 2 on and ends at less than half the fixed model's; firmware_sim's WoodBerryRun
// gives the same numbers bit for bit.
void wood_berry_gain_error() {
  const Index K = 40;
  const double skew[2][2] = {{1 / 1.2, 1 / 0.8}, {1 / 0.8, 1 / 1.2}};
  static WbAdaptive fixed, adaptive;
  const ipilc::RlsSettings<double> rls{};
  const WbResult f = wood_berry(fixed, skew, nullptr, K), a = wood_berry(adaptive, skew, &rls, K);
  std::printf("wood-berry, model gains x1.2 (diagonal) and x0.8 of the plant's: E_p(1) %.3g; fixed, adaptive:\n",
              f.errors[0]);
  for (Index k : {2, 5, 10, 20, 30, 40})
    std::printf("  E_p(%d) %.3g %.3g\n", int(k), f.errors[size_t(k - 1)], a.errors[size_t(k - 1)]);
  CHECK(a.errors[0] == f.errors[0]);  // batch 1 runs on the same (nominal) model
  bool below = true;
  for (Index k = 1; k < K; ++k) below = below && a.errors[size_t(k)] < f.errors[size_t(k)];
  CHECK(below);
  CHECK(a.errors[size_t(K - 1)] < 0.5 * f.errors[size_t(K - 1)]);
  CHECK(a.unexcited == 0 && a.rejected == 0 && a.faulty == 0);
  // As well as the first-order model would do with the plant's own gains (1.56e-9 at batch 40).
  static WbAdaptive told;
  WbAdaptive::Model right = ipilc::WoodBerryLoop<double>::model();
  for (Index l = 0; l < ipilc::WoodBerry::m1; ++l)
    for (int j = 0; j < 2; ++j)
      for (int i = 0; i < 2; ++i) right.b(l * 2 + j, i) *= skew[j][i];
  const WbResult o = wood_berry(told, skew, nullptr, K, false, &right);
  std::printf("  the model with the plant's gains: E_p(%d) %.3g\n", int(K), o.errors[size_t(K - 1)]);
  CHECK(a.errors[size_t(K - 1)] < 1.1 * o.errors[size_t(K - 1)]);
  // firmware_sim's run of the same case: the same E_p and model, bit for bit.
  fwsim::WoodBerrySpec spec;
  spec.iterations = K;
  for (int j = 0; j < 2; ++j)
    for (int i = 0; i < 2; ++i) spec.plant_gain[j][i] = skew[j][i];
  spec.adapt = true;
  static fwsim::WoodBerryRun<double> sim(spec, ipilc::WoodBerryLoop<double>::settings());
  CHECK(sim.status() == ipilc::Status::ok && sim.run() == ipilc::Status::ok);
  CHECK(sim.errors() == a.errors);
  CHECK(sim.controller().model().a == a.model.a && sim.controller().model().b == a.model.b);
}

// (d) with the model of the column's own structure (n = 2, m = 9, the plant's orders), the plant
// nominal and the model's gains 0.8 times the plant's on the diagonal and 1.2 times off it (the
// pattern that hurts this model most): the adapted model has the lower E_p from batch 2 on and
// ends at less than a tenth of the fixed model's.
void wood_berry_gain_error_exact_orders() {
  using WB = ipilc::WoodBerry;
  using A = ipilc::Adaptive<double, WB::n, WB::m, WB::N, WB::M, ipilc::NoLimiter, 2, 2>;
  constexpr int T = WB::T;
  const Index K = 40;
  const double skew[2][2] = {{0.8, 1.2}, {1.2, 0.8}};
  double values[WB::s];
  const auto task = ipilc::wood_berry_task<double>(values);
  const auto model = ipilc::wood_berry_model<double, WB::n, WB::m, 2, 2>(skew);
  const auto tuning = ipilc::WoodBerryLoop<double>::tuning();
  const typename A::TuningT tun{tuning.Q, tuning.S};
  const ipilc::RlsSettings<double> rls{};
  static A ctl[3];  // fixed, adapted, and the model with the plant's own gains (the nominal column)
  std::vector<double> e[3];
  for (int c = 0; c < 3; ++c) {
    std::vector<double> y(2 * (T + 1)), u(2 * T), r(2 * (T + 1));
    ipilc::Batch<double> batch(y.data(), u.data(), r.data(), T, ipilc::Channels{2, 2});
    ipilc::initial_reference(ipilc::InitialReference::smooth, task, batch.r);
    const auto right = ipilc::wood_berry_model<double, WB::n, WB::m, 2, 2>();
    CHECK(ctl[c].setup(c == 2 ? right : model, tun, task, batch, ipilc::WoodBerryLoop<double>::settings(), nullptr,
                       c == 1 ? &rls : nullptr) == ipilc::Status::ok);
    ipilc::CarimaPlant<double, WB::n, WB::m, 2, 2> plant(ipilc::wood_berry_model<double, WB::n, WB::m, 2, 2>());
    e[c].resize(size_t(K));
    std::vector<Index> faults{std::vector<Index>(size_t(K))};
    const ipilc::Record<double> rec{e[c].data(), faults.data(), nullptr, nullptr, nullptr, 0};
    CHECK(ipilc::run(ctl[c], plant, K, rec) == ipilc::Status::ok);
  }
  std::printf("wood-berry, n = 2, m = 9, model gains x0.8 (diagonal) and x1.2: E_p(1) %.3g; fixed, adaptive:\n",
              e[0][0]);
  for (Index k : {2, 5, 10, 20, 30, 40})
    std::printf("  E_p(%d) %.3g %.3g\n", int(k), e[0][size_t(k - 1)], e[1][size_t(k - 1)]);
  bool below = true;
  for (Index k = 1; k < K; ++k) below = below && e[1][size_t(k)] < e[0][size_t(k)];
  CHECK(below && e[1][0] == e[0][0]);
  CHECK(e[1][size_t(K - 1)] < 0.1 * e[0][size_t(K - 1)]);
  // but far from the model that is right to begin with (2.1e-14 at batch 40)
  std::printf("  the model with the plant's gains: E_p(%d) %.3g\n", int(K), e[2][size_t(K - 1)]);
  CHECK(e[2][size_t(K - 1)] < 1e-2 * e[1][size_t(K - 1)]);
  std::printf("  %d batch(es) without excitation, %d estimate(s) rejected\n", int(ctl[1].unexcited()),
              int(ctl[1].rejected()));
  CHECK(ctl[1].rejected() == 0 && ctl[1].faulty() == 0);
}

int main() {
  miso_rows();
  one_by_one_is_siso();
  without_rls_is_the_controller();
  lost_output_teaches_nothing();
  wood_berry_gain_error();
  wood_berry_gain_error_exact_orders();
  return report("test_adaptive_mimo");
}
