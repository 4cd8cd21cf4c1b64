// The fixed-size <2,2,4,3>, the dynamic and the float instantiations give the same numbers on the
// paper's cases (double to 1e-12, float to float accuracy), and the step needs no per-sample solve.
#include <vector>

#include "check.hpp"
#include "ipilc.hpp"

using ipilc::Index;

template <class Scalar, int n, int m, int N, int M>
std::vector<double> errors_of(const ipilc::PaperCase& pc, Scalar lambda0, Index K) {
  const auto model = ipilc::model_of<Scalar, n, m>(pc);
  ipilc::Gains<Scalar, n, m, N, M> gains;
  CHECK(gains.compute(model, ipilc::tuning_of<Scalar, N, M>(pc)) == ipilc::Status::ok);
  const Index T = pc.T;
  Scalar values[4];
  for (int i = 0; i < 4; ++i) values[i] = Scalar(pc.values[i]);
  std::vector<Scalar> y(T + 1), u(T), r(T + 1), e(K), yk(T + 1), uk(T), rk(T + 1);
  std::vector<Index> faults(K);
  ipilc::Batch<Scalar> batch(y.data(), u.data(), r.data(), T, pc.times, 4);
  CHECK(batch.check() == ipilc::Status::ok);
  batch.reset();
  ipilc::initial_reference(ipilc::InitialReference::linear, pc.times, values, 4, batch.r);
  ipilc::Controller<Scalar, n, m, N, M> ctl(gains, batch, lambda0);
  ipilc::CarimaPlant<Scalar, n, m> plant(model);
  ipilc::run(ctl, plant, K, static_cast<const Scalar*>(nullptr),
             ipilc::Record<Scalar>{e.data(), faults.data(), yk.data(), uk.data(), rk.data(), 1});
  return std::vector<double>(e.begin(), e.end());
}

int main() {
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
  // Checks report faults instead of throwing.
  ipilc::Carima<double> bad{Eigen::VectorXd::Constant(2, 1.0), Eigen::VectorXd::Zero(2)};
  CHECK(bad.check() == ipilc::Status::b_all_zero);
  ipilc::Tuning<double> notspd{-Eigen::MatrixXd::Identity(3, 3), Eigen::MatrixXd::Identity(2, 2)};
  ipilc::Carima<double> good{Eigen::VectorXd::Constant(2, 0.1), Eigen::VectorXd::Constant(1, 1.0)};
  ipilc::Gains<double> g;
  CHECK(g.compute(good, notspd) == ipilc::Status::q_not_spd);
  CHECK(ipilc::Controller<double>::check_lambda0(-2.5) == ipilc::Status::lambda0);
  // A dead-time model whose horizon never sees the input, and gains never computed: reported, and a
  // controller built on them falls back to u(t,k-1) at every sample instead of reading garbage.
  ipilc::Carima<double> delayed{Eigen::VectorXd::Constant(1, -0.5), Eigen::Vector3d(0.0, 0.0, 1.0)};
  ipilc::Tuning<double> short_horizon{Eigen::MatrixXd::Identity(2, 2), Eigen::MatrixXd::Identity(1, 1)};
  CHECK(g.compute(delayed, short_horizon) == ipilc::Status::delay);
  ipilc::Gains<double> never;
  CHECK(never.status == ipilc::Status::no_gains);
  const int times[] = {3};
  double y[6] = {}, u[5] = {1, 2, 3, 4, 5}, r[6] = {0, 1, 2, 3, 4, 5};
  ipilc::Controller<double> idle(never, ipilc::Batch<double>(y, u, r, 5, times, 1), -0.5);
  idle.begin_batch();
  for (int t = 0; t < 5; ++t) CHECK(idle.step(0.1 * t) == u[t]);
  CHECK(std::isnan(idle.end_batch(1.0)));
  CHECK(idle.faults() == 6);
  return report("test_instantiations");
}
