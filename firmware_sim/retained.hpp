// How a firmware keeps what IPILC learned across a reset (docs/operations.md). The batch memory
// y(.,k), u(.,k), r(.,k+1) is the whole learned state (ipilc::Batch); between batches the firmware
// copies it, with the batch count and a fingerprint of its design, into one of two snapshots that
// live in retained RAM (a .noinit section the startup code does not clear) or are written to flash,
// each sealed by a CRC-32. After a reset, restore() puts the newest intact one of this design
// back, and Controller::setup(.., Start::memory) goes on from it. A reset in the middle of a batch
// loses only that batch; one while a snapshot is written, that batch and the one before.
// No heap, no exceptions: it builds with the embedded flags (tests/cpp/test_retained.cpp).
#pragma once

#include <cstddef>
#include <cstdint>

#include "ipilc.hpp"

namespace fwsim {

// CRC-32 (IEEE 802.3, reflected, polynomial 0xEDB88320), bit by bit: small code, no table.
inline std::uint32_t crc32(const void* data, std::size_t size, std::uint32_t crc = 0) {
  const unsigned char* p = static_cast<const unsigned char*>(data);
  crc = ~crc;
  for (std::size_t i = 0; i < size; ++i) {
    crc ^= p[i];
    for (int bit = 0; bit < 8; ++bit) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
  }
  return ~crc;
}

// A fingerprint of what a state belongs to: the model, the tuning, the task, the reference and
// lambda0 as applied (0 with the fixed reference). A snapshot of another design is refused, as
// ipilc.State refuses it in Python. With ny outputs and nu inputs (docs/mimo.md) the stacked model
// and weights, the output of each point and the channels count too, and lambda0s (Settings::
// lambda0s: one rate per output, or null for lambda0 on all); SISO's fingerprint is as it was.
template <class Scalar, int n, int m, int N, int M, int ny, int nu>
std::uint32_t fingerprint(const ipilc::Carima<Scalar, n, m, ny, nu>& model,
                          const ipilc::Tuning<Scalar, N, M, ny, nu>& tuning, const ipilc::Task<Scalar>& task,
                          ipilc::ReferenceMode mode, Scalar lambda0, const Scalar* lambda0s = nullptr) {
  std::uint32_t c = crc32(model.a.data(), sizeof(Scalar) * std::size_t(model.a.size()));
  c = crc32(model.b.data(), sizeof(Scalar) * std::size_t(model.b.size()), c);
  c = crc32(tuning.Q.data(), sizeof(Scalar) * std::size_t(tuning.Q.size()), c);
  c = crc32(tuning.S.data(), sizeof(Scalar) * std::size_t(tuning.S.size()), c);
  c = crc32(&tuning.gamma, sizeof(Scalar), c);
  c = crc32(task.times, sizeof(int) * std::size_t(task.s), c);
  c = crc32(task.values, sizeof(Scalar) * std::size_t(task.s), c);
  const std::int64_t T = task.T;
  const int reference = int(mode);
  if (mode == ipilc::ReferenceMode::fixed) lambda0 = Scalar(0);  // not used: not part of the design
  c = crc32(&T, sizeof T, c);
  c = crc32(&reference, sizeof reference, c);
  c = crc32(&lambda0, sizeof(Scalar), c);
  if (model.outputs() == 1 && model.inputs() == 1) return c;
  const std::int64_t channels[2] = {model.outputs(), model.inputs()};
  c = crc32(channels, sizeof channels, c);
  for (ipilc::Index i = 0; i < task.s; ++i) {
    const std::int64_t j = task.output(i);
    c = crc32(&j, sizeof j, c);
  }
  if (lambda0s && mode == ipilc::ReferenceMode::updating)
    c = crc32(lambda0s, sizeof(Scalar) * std::size_t(model.outputs()), c);
  return c;
}

// One snapshot: a standard-layout struct of fixed size for a batch of T samples of ny outputs and
// nu inputs, time-major as ipilc::Batch holds them.
template <class Scalar, int T, int ny = 1, int nu = 1>
struct Snapshot {
  static constexpr std::uint32_t magic_value = 0x434C5049u;  // "IPLC"
  static constexpr std::uint32_t layout = 1;                 // this struct's version
  static constexpr int Y = (T + 1) * ny, U = T * nu;         // values of y (and r), of u

  std::uint32_t magic, version, design, iteration;  // iteration: batches ended
  Scalar y[Y], u[U], r[Y];                          // y(.,k), u(.,k), r(.,k+1)
  std::uint32_t crc;                                // of everything above

  void save(const ipilc::Batch<Scalar>& batch, std::uint32_t design_, std::uint32_t iteration_) {
    magic = magic_value;
    version = layout;
    design = design_;
    iteration = iteration_;
    for (int i = 0; i < Y; ++i) y[i] = batch.y[i], r[i] = batch.r[i];
    for (int i = 0; i < U; ++i) u[i] = batch.u[i];
    crc = crc32(this, offsetof(Snapshot, crc));
  }

  // Intact (magic, version, CRC) and of this design.
  bool valid(std::uint32_t design_) const {
    return magic == magic_value && version == layout && design == design_ &&
           crc == crc32(this, offsetof(Snapshot, crc));
  }

  void restore(ipilc::Batch<Scalar>& batch) const {
    for (int i = 0; i < Y; ++i) batch.y[i] = y[i], batch.r[i] = r[i];
    for (int i = 0; i < U; ++i) batch.u[i] = u[i];
  }
};

// Two snapshots, written in turn: a reset while one is being written (it is then invalid) leaves
// the other, one batch older. Retained RAM or flash: 2 x (3T+2) values and 20 bytes each (with ny
// outputs and nu inputs, 2 (T+1) ny + T nu values).
template <class Scalar, int T, int ny = 1, int nu = 1>
struct Retained {
  using Slot = Snapshot<Scalar, T, ny, nu>;
  static_assert(offsetof(Slot, crc) == 16 + sizeof(Scalar) * (2 * Slot::Y + Slot::U),
                "no padding inside what the CRC covers");
  Slot slot[2];

  // Between batches (after end_batch): the batch memory and the count, into the older slot.
  void save(const ipilc::Batch<Scalar>& batch, std::uint32_t design, std::uint32_t iteration) {
    slot[iteration % 2].save(batch, design, iteration);
  }

  // After a reset: the newest intact snapshot of this design back into the batch memory; returns
  // the batches it had ended, or -1 when there is none (damaged, another design, first boot).
  long restore(ipilc::Batch<Scalar>& batch, std::uint32_t design) const {
    if (batch.T != T || batch.ny != ny || batch.nu != nu) return -1;
    const bool a = slot[0].valid(design), b = slot[1].valid(design);
    if (!a && !b) return -1;
    const Slot& s = a && (!b || slot[0].iteration > slot[1].iteration) ? slot[0] : slot[1];
    s.restore(batch);
    return long(s.iteration);
  }
};

}  // namespace fwsim
