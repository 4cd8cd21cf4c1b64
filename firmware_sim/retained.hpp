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
// ipilc.State refuses it in Python.
template <class Scalar, int n, int m, int N, int M>
std::uint32_t fingerprint(const ipilc::Carima<Scalar, n, m>& model, const ipilc::Tuning<Scalar, N, M>& tuning,
                          const ipilc::Task<Scalar>& task, ipilc::ReferenceMode mode, Scalar lambda0) {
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
  return crc32(&lambda0, sizeof(Scalar), c);
}

// One snapshot: a standard-layout struct of fixed size for a batch of T samples.
template <class Scalar, int T>
struct Snapshot {
  static constexpr std::uint32_t magic_value = 0x434C5049u;  // "IPLC"
  static constexpr std::uint32_t layout = 1;                 // this struct's version

  std::uint32_t magic, version, design, iteration;  // iteration: batches ended
  Scalar y[T + 1], u[T], r[T + 1];                  // y(.,k), u(.,k), r(.,k+1)
  std::uint32_t crc;                                // of everything above

  void save(const ipilc::Batch<Scalar>& batch, std::uint32_t design_, std::uint32_t iteration_) {
    magic = magic_value;
    version = layout;
    design = design_;
    iteration = iteration_;
    for (int t = 0; t <= T; ++t) y[t] = batch.y[t], r[t] = batch.r[t];
    for (int t = 0; t < T; ++t) u[t] = batch.u[t];
    crc = crc32(this, offsetof(Snapshot, crc));
  }

  // Intact (magic, version, CRC) and of this design.
  bool valid(std::uint32_t design_) const {
    return magic == magic_value && version == layout && design == design_ &&
           crc == crc32(this, offsetof(Snapshot, crc));
  }

  void restore(ipilc::Batch<Scalar>& batch) const {
    for (int t = 0; t <= T; ++t) batch.y[t] = y[t], batch.r[t] = r[t];
    for (int t = 0; t < T; ++t) batch.u[t] = u[t];
  }
};

// Two snapshots, written in turn: a reset while one is being written (it is then invalid) leaves
// the other, one batch older. Retained RAM or flash: 2 x (3T+2) values and 20 bytes each.
template <class Scalar, int T>
struct Retained {
  using Slot = Snapshot<Scalar, T>;
  static_assert(offsetof(Slot, crc) == 16 + sizeof(Scalar) * (3 * T + 2), "no padding inside what the CRC covers");
  Slot slot[2];

  // Between batches (after end_batch): the batch memory and the count, into the older slot.
  void save(const ipilc::Batch<Scalar>& batch, std::uint32_t design, std::uint32_t iteration) {
    slot[iteration % 2].save(batch, design, iteration);
  }

  // After a reset: the newest intact snapshot of this design back into the batch memory; returns
  // the batches it had ended, or -1 when there is none (damaged, another design, first boot).
  long restore(ipilc::Batch<Scalar>& batch, std::uint32_t design) const {
    if (batch.T != T) return -1;
    const bool a = slot[0].valid(design), b = slot[1].valid(design);
    if (!a && !b) return -1;
    const Slot& s = a && (!b || slot[0].iteration > slot[1].iteration) ? slot[0] : slot[1];
    s.restore(batch);
    return long(s.iteration);
  }
};

}  // namespace fwsim
