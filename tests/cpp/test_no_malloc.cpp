// Debug only: the step, the batch change, the in-place reference update and the fault path
// allocate nothing, for the dynamic-size and the fixed-size instantiation (EIGEN_RUNTIME_NO_MALLOC).
#include "no_malloc.hpp"  // first: before Eigen

#include <limits>
#include <vector>

#include "check.hpp"
#include "ipilc.hpp"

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
  CHECK(ctl.setup(model, ipilc::tuning_of<double, N, M>(pc), task, batch, ipilc::ReferenceMode::updating,
                  pc.lambda0) == ipilc::Status::ok);
  ipilc::CarimaPlant<double, n, m> plant(model);
  const ipilc::Record<double> rec{errors.data(), faults.data(), yk.data(), uk.data(), rk.data(), 1};

  Eigen::internal::set_is_malloc_allowed(false);
  ipilc::run(ctl, plant, K, static_cast<const double*>(nullptr), rec);  // several batches, UR in place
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

int main() {
  // The guard is live: an allocation under it is caught.
  Eigen::internal::set_is_malloc_allowed(false);
  { Eigen::VectorXd probe(16); (void)probe; }
  Eigen::internal::set_is_malloc_allowed(true);
  CHECK(eigen_assert_failures == 1);
  eigen_assert_failures = 0;

  for (const ipilc::PaperCase& pc : ipilc::paper_cases) {
    run_without_malloc<ipilc::Dynamic, ipilc::Dynamic, ipilc::Dynamic, ipilc::Dynamic>(pc);
    run_without_malloc<2, 2, 4, 3>(pc);
  }
  CHECK(eigen_assert_failures == 0);
  return report("test_no_malloc");
}
