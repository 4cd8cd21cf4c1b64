// The learned state across a reset (firmware_sim/retained.hpp): a snapshot taken after each batch,
// a reset in the middle of the next batch, and a new controller restored from the snapshot runs on
// bit for bit as the one that never stopped; a damaged snapshot or one of another design is refused.
// Saving and restoring allocate nothing (EIGEN_RUNTIME_NO_MALLOC and a counting operator new).
#include "no_malloc.hpp"  // first: before Eigen

#include <cstdlib>
#include <cstring>
#include <new>
#include <vector>

#include "check.hpp"
#include "retained.hpp"

static long heap_news = 0;
void* operator new(std::size_t size) {
  ++heap_news;
  if (void* p = std::malloc(size ? size : 1)) return p;
  std::abort();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

using ipilc::Index;
constexpr int T = 100;  // the paper's cases

// One batch of ctl against plant; `steps` < T stops it there (a reset), without end_batch.
template <class Ctl, class Plant, class Scalar>
Scalar batch(Ctl& ctl, Plant& plant, Index steps, std::vector<Scalar>& u_out) {
  ctl.begin_batch();
  plant.reset();
  for (Index t = 0; t < steps; ++t) {
    u_out[size_t(t)] = ctl.step(plant.output(Scalar(0)));
    plant.input(u_out[size_t(t)]);
  }
  return steps == T ? ctl.end_batch(plant.output(Scalar(0))) : Scalar(0);
}

template <class Scalar, int n, int m, int N, int M>
void check_case(const ipilc::PaperCase& pc) {
  Scalar values[4];
  const ipilc::Task<Scalar> task = ipilc::task_of(pc, values);
  const auto model = ipilc::model_of<Scalar, n, m>(pc);
  const auto tuning = ipilc::tuning_of<Scalar, N, M>(pc);
  const auto mode = ipilc::ReferenceMode::updating;
  const Scalar lambda0 = Scalar(pc.lambda0);
  const std::uint32_t design = fwsim::fingerprint(model, tuning, task, mode, lambda0);
  const int K = 10, reset_after = 6;

  // The controller that never stops.
  std::vector<Scalar> y0(T + 1), u0(T), r0(T + 1), us(T);
  ipilc::Batch<Scalar> b0(y0.data(), u0.data(), r0.data(), T);
  ipilc::initial_reference(ipilc::InitialReference::smooth, task, b0.r);
  ipilc::Controller<Scalar, n, m, N, M> whole;
  CHECK(whole.setup(model, tuning, task, b0, mode, lambda0) == ipilc::Status::ok);
  ipilc::CarimaPlant<Scalar, n, m> plant(model);
  std::vector<Scalar> errors(K);
  std::vector<std::vector<Scalar>> inputs(K, std::vector<Scalar>(T));
  for (int k = 0; k < K; ++k) errors[size_t(k)] = batch(whole, plant, T, inputs[size_t(k)]);

  // The firmware: a snapshot after every batch, then a reset 40 samples into batch 7.
  static fwsim::Retained<Scalar, T> keep;  // in a firmware: __attribute__((section(".noinit")))
  std::vector<Scalar> y(T + 1), u(T), r(T + 1);
  {
    ipilc::Batch<Scalar> b(y.data(), u.data(), r.data(), T);
    ipilc::initial_reference(ipilc::InitialReference::smooth, task, b.r);
    ipilc::Controller<Scalar, n, m, N, M> before;
    CHECK(before.setup(model, tuning, task, b, mode, lambda0) == ipilc::Status::ok);
    for (int k = 0; k < reset_after; ++k) {
      batch(before, plant, T, us);
      const long news = heap_news;
      Eigen::internal::set_is_malloc_allowed(false);
      keep.save(before.batch(), design, std::uint32_t(k + 1));
      Eigen::internal::set_is_malloc_allowed(true);
      CHECK(heap_news == news);
    }
    batch(before, plant, 40, us);  // the working memory now mixes batches 6 and 7
  }
  for (Scalar& x : y) x = Scalar(1e30);  // and is lost with the reset

  // After the reset: restore, set up from memory, run on.
  ipilc::Batch<Scalar> b(y.data(), u.data(), r.data(), T);
  CHECK(keep.valid(design) && keep.iteration == std::uint32_t(reset_after));
  const long news = heap_news;
  Eigen::internal::set_is_malloc_allowed(false);
  CHECK(keep.restore(b, design));
  Eigen::internal::set_is_malloc_allowed(true);
  CHECK(heap_news == news);
  ipilc::Controller<Scalar, n, m, N, M> after;
  CHECK(after.setup(model, tuning, task, b, mode, lambda0, ipilc::Start::memory) == ipilc::Status::ok);
  for (int k = reset_after; k < K; ++k) {
    CHECK(batch(after, plant, T, us) == errors[size_t(k)]);  // bit for bit
    CHECK(std::memcmp(us.data(), inputs[size_t(k)].data(), sizeof(Scalar) * T) == 0);
  }

  // Refused: another design (lambda0), a flipped bit anywhere, another layout.
  CHECK(!keep.valid(fwsim::fingerprint(model, tuning, task, mode, Scalar(-0.5))));
  fwsim::Retained<Scalar, T> damaged = keep;
  reinterpret_cast<unsigned char*>(damaged.u)[17] ^= 0x10;
  CHECK(!damaged.valid(design) && !damaged.restore(b, design));
  damaged = keep;
  damaged.version = 2;
  CHECK(!damaged.valid(design));
}

int main() {
  CHECK(fwsim::crc32("123456789", 9) == 0xCBF43926u);  // the CRC-32 check value
  constexpr int D = ipilc::Dynamic;
  for (const ipilc::PaperCase& pc : ipilc::paper_cases) {
    check_case<double, 2, 2, 4, 3>(pc);
    check_case<float, 2, 2, 4, 3>(pc);
    check_case<double, D, D, D, D>(pc);
  }
  CHECK(eigen_assert_failures == 0);
  return report("test_retained");
}
