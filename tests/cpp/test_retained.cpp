// The learned state across a reset (firmware_sim/retained.hpp): a snapshot taken after each batch,
// a reset in the middle of the next batch (or while a snapshot is written), and a new controller
// restored from the newest intact snapshot runs on bit for bit as the one that never stopped; a
// damaged snapshot, another layout or another design is refused. The paper's cases (SISO) and the
// Wood-Berry column (2 outputs, 2 inputs: ipilc::WoodBerryLoop).
// Saving and restoring allocate nothing (EIGEN_RUNTIME_NO_MALLOC and a counting operator new).
#include "no_malloc.hpp"  // first: before Eigen

#include <cstring>
#include <vector>

#include "check.hpp"
#include "heap_count.hpp"
#include "retained.hpp"
#include "ipilc/detail/paper_cases.hpp"
#include "ipilc/detail/wood_berry.hpp"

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

// A new controller set up from restored memory: batches done+1..K equal the ones the controller
// that never stopped ran, bit for bit.
template <class Scalar, int n, int m, int N, int M>
void run_on(const ipilc::Carima<Scalar, n, m>& model, const ipilc::Tuning<Scalar, N, M>& tuning,
            const ipilc::Task<Scalar>& task, const ipilc::Batch<Scalar>& b, ipilc::ReferenceMode mode, Scalar lambda0,
            long done, int K, const std::vector<Scalar>& errors, const std::vector<std::vector<Scalar>>& inputs) {
  ipilc::CarimaPlant<Scalar, n, m> plant(model);
  ipilc::Controller<Scalar, n, m, N, M> after;
  CHECK(after.setup(model, tuning, task, b, ipilc::Settings<Scalar>{mode, lambda0, ipilc::Start::memory}) ==
        ipilc::Status::ok);
  std::vector<Scalar> us(T);
  for (long k = done; k < K; ++k) {
    CHECK(batch(after, plant, T, us) == errors[size_t(k)]);
    CHECK(std::memcmp(us.data(), inputs[size_t(k)].data(), sizeof(Scalar) * T) == 0);
  }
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
  CHECK(whole.setup(model, tuning, task, b0, ipilc::Settings<Scalar>{mode, lambda0}) == ipilc::Status::ok);
  ipilc::CarimaPlant<Scalar, n, m> plant(model);
  std::vector<Scalar> errors(K);
  std::vector<std::vector<Scalar>> inputs(K, std::vector<Scalar>(T));
  for (int k = 0; k < K; ++k) errors[size_t(k)] = batch(whole, plant, T, inputs[size_t(k)]);

  // The firmware: a snapshot after every batch, then a reset 40 samples into batch 7.
  static fwsim::Retained<Scalar, T> keep;  // in a firmware: __attribute__((section(".noinit")))
  keep = fwsim::Retained<Scalar, T>{};
  std::vector<Scalar> y(T + 1), u(T), r(T + 1);
  ipilc::Batch<Scalar> b(y.data(), u.data(), r.data(), T);
  {
    ipilc::initial_reference(ipilc::InitialReference::smooth, task, b.r);
    ipilc::Controller<Scalar, n, m, N, M> before;
    CHECK(before.setup(model, tuning, task, b, ipilc::Settings<Scalar>{mode, lambda0}) == ipilc::Status::ok);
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
  for (Scalar& x : u) x = Scalar(-1e30);

  // After the reset: the newest snapshot back, set up from memory, run on.
  const long news = heap_news;
  Eigen::internal::set_is_malloc_allowed(false);
  const long done = keep.restore(b, design);
  Eigen::internal::set_is_malloc_allowed(true);
  CHECK(heap_news == news);
  CHECK(done == reset_after);
  run_on(model, tuning, task, b, mode, lambda0, done, K, errors, inputs);

  // A reset while the snapshot of batch 6 was written: that slot is damaged, the other (batch 5)
  // comes back, and batch 6 runs again as it first ran.
  fwsim::Retained<Scalar, T> torn = keep;
  torn.slot[reset_after % 2].u[3] += Scalar(1);  // half written: its CRC no longer matches
  CHECK(torn.restore(b, design) == reset_after - 1);
  run_on(model, tuning, task, b, mode, lambda0, reset_after - 1, K, errors, inputs);

  // Refused: another design; a flipped bit in both slots; another layout version, even with its CRC.
  CHECK(keep.restore(b, fwsim::fingerprint(model, tuning, task, mode, Scalar(-0.5))) == -1);
  fwsim::Retained<Scalar, T> damaged = keep;
  for (auto& slot : damaged.slot) reinterpret_cast<unsigned char*>(slot.u)[17] ^= 0x10;
  CHECK(damaged.restore(b, design) == -1);
  damaged = keep;
  using Slot = typename fwsim::Retained<Scalar, T>::Slot;
  for (auto& slot : damaged.slot) {
    slot.version = 2;
    slot.crc = fwsim::crc32(&slot, offsetof(Slot, crc));
  }
  CHECK(damaged.restore(b, design) == -1);

  // The fingerprint changes with every part of the design, and ignores lambda0 with the fixed reference.
  const auto differs = [&](const auto& mdl, const auto& tun, const ipilc::Task<Scalar>& tsk, ipilc::ReferenceMode md) {
    return fwsim::fingerprint(mdl, tun, tsk, md, lambda0) != design;
  };
  auto tun = tuning;
  tun.gamma = Scalar(0.5);
  CHECK(differs(model, tun, task, mode));
  tun = tuning;
  tun.Q(1, 1) *= Scalar(2);
  CHECK(differs(model, tun, task, mode));
  tun = tuning;
  tun.S(0, 0) *= Scalar(2);
  CHECK(differs(model, tun, task, mode));
  auto mdl = model;
  mdl.a[0] += Scalar(0.1);
  CHECK(differs(mdl, tuning, task, mode));
  mdl = model;
  mdl.b[1] += Scalar(0.1);
  CHECK(differs(mdl, tuning, task, mode));
  Scalar values2[4] = {values[0], values[1], values[2], values[3] + Scalar(1)};
  CHECK(differs(model, tuning, ipilc::Task<Scalar>{task.times, values2, task.s, task.T}, mode));
  const int times2[4] = {task.times[0], task.times[1], task.times[2], task.times[3] - 1};
  CHECK(differs(model, tuning, ipilc::Task<Scalar>{times2, values, task.s, task.T}, mode));
  CHECK(differs(model, tuning, task, ipilc::ReferenceMode::fixed));
  CHECK(fwsim::fingerprint(model, tuning, task, ipilc::ReferenceMode::fixed, lambda0) ==
        fwsim::fingerprint(model, tuning, task, ipilc::ReferenceMode::fixed, Scalar(-0.3)));
}

// The Wood-Berry column at fixed sizes: snapshots after batches 1..5, a reset 20 samples into batch
// 6, and a new loop restored from memory runs batches 6..K as the loop that never stopped, bit for
// bit; a snapshot of another design or of other channels is refused.
template <class Scalar>
void check_wood_berry() {
  using Loop = ipilc::WoodBerryLoop<Scalar>;
  constexpr int TW = Loop::T, K = 9, reset_after = 5;
  using Keep = fwsim::Retained<Scalar, TW, Loop::ny, Loop::nu>;
  Scalar values[ipilc::WoodBerry::s];
  const ipilc::Task<Scalar> task = ipilc::wood_berry_task<Scalar>(values);
  const auto settings = Loop::settings();
  const std::uint32_t design =
      fwsim::fingerprint(Loop::model(), Loop::tuning(), task, settings.reference, settings.lambda0);
  const auto step_of = [](Loop& loop, std::vector<Scalar>& u_out) {
    return [&loop, &u_out](Index t, const Scalar* y, Scalar* u) {
      loop.ctl.step(y, u);
      u_out[size_t(2 * t)] = u[0];
      u_out[size_t(2 * t + 1)] = u[1];
    };
  };
  static Loop whole, before, after;  // (static: the loops hold their memory, 2.6 KB in double)
  CHECK(whole.setup(settings) == ipilc::Status::ok);
  std::vector<Scalar> errors(K), us(2 * TW);
  std::vector<std::vector<Scalar>> inputs(K, std::vector<Scalar>(2 * TW));
  for (int k = 0; k < K; ++k) errors[size_t(k)] = whole.batch(step_of(whole, inputs[size_t(k)]));

  static Keep keep;
  keep = Keep{};
  CHECK(before.setup(settings) == ipilc::Status::ok);
  for (int k = 0; k < reset_after; ++k) {
    before.batch(step_of(before, us));
    const long news = heap_news;
    Eigen::internal::set_is_malloc_allowed(false);
    keep.save(before.ctl.batch(), design, std::uint32_t(k + 1));
    Eigen::internal::set_is_malloc_allowed(true);
    CHECK(heap_news == news);
  }
  Scalar y[2], u[2];
  before.ctl.begin_batch();
  before.plant.reset();
  for (Index t = 0; t < 20; ++t) {  // the working memory now mixes batches 5 and 6, then the reset
    before.plant.output(nullptr, y);
    before.ctl.step(y, u);
    before.plant.input(u);
  }
  ipilc::Batch<Scalar> b = after.batch_memory();
  for (Index i = 0; i < b.y.size(); ++i) b.y[i] = Scalar(1e30), b.r[i] = Scalar(-1e30);
  const long news = heap_news;
  Eigen::internal::set_is_malloc_allowed(false);
  const long done = keep.restore(b, design);
  Eigen::internal::set_is_malloc_allowed(true);
  CHECK(heap_news == news && done == reset_after);
  auto from_memory = settings;
  from_memory.start = ipilc::Start::memory;
  CHECK(after.ctl.setup(Loop::model(), Loop::tuning(), task, b, from_memory) == ipilc::Status::ok);
  for (long k = done; k < K; ++k) {
    CHECK(after.batch(step_of(after, us)) == errors[size_t(k)]);
    CHECK(std::memcmp(us.data(), inputs[size_t(k)].data(), sizeof(Scalar) * us.size()) == 0);
  }
  // Refused: another lambda0 (on both outputs, or on one), a point moved to the other output, and a
  // batch memory of other channels.
  CHECK(keep.restore(b, fwsim::fingerprint(Loop::model(), Loop::tuning(), task, settings.reference, Scalar(-0.5))) ==
        -1);
  const Scalar rates[2] = {settings.lambda0, Scalar(-0.5)};
  CHECK(keep.restore(b, fwsim::fingerprint(Loop::model(), Loop::tuning(), task, settings.reference, settings.lambda0,
                                           rates)) == -1);
  int swapped[ipilc::WoodBerry::s] = {1, 0, 0, 1, 0, 1};
  ipilc::Task<Scalar> other = task;
  other.outputs = swapped;
  CHECK(keep.restore(
            b, fwsim::fingerprint(Loop::model(), Loop::tuning(), other, settings.reference, settings.lambda0)) == -1);
  std::vector<Scalar> y1(TW + 1), u1(TW), r1(TW + 1);
  ipilc::Batch<Scalar> siso(y1.data(), u1.data(), r1.data(), TW);
  CHECK(keep.restore(siso, design) == -1);
}

int main() {
  CHECK(fwsim::crc32("123456789", 9) == 0xCBF43926u);  // the CRC-32 check value
  constexpr int D = ipilc::Dynamic;
  for (const ipilc::PaperCase& pc : ipilc::paper_cases) {
    check_case<double, 2, 2, 4, 3>(pc);
    check_case<float, 2, 2, 4, 3>(pc);
    check_case<double, D, D, D, D>(pc);
  }
  check_wood_berry<double>();
  check_wood_berry<float>();
  CHECK(eigen_assert_failures == 0);
  return report("test_retained");
}
