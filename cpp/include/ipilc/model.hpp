// The CARIMA model A(q^-1) y = B(q^-1) u + w of eqs. (1)-(3): constant description. ny outputs and
// nu inputs (docs/mimo.md); SISO (ny = nu = 1) is the paper's model, a and b its coefficient vectors.
#pragma once

#include <cmath>

#include "ipilc/types.hpp"

namespace ipilc {

template <class Scalar, int n = Dynamic, int m = Dynamic, int ny = 1, int nu = 1>
struct Carima {
  using Sz = Sizes<Scalar, n, m, 1, 1, ny, nu>;
  typename Sz::ModelA a;  // A_1..A_n of eq. (2) stacked (n ny x ny); the leading I of A is implied
  typename Sz::ModelB b;  // B_1..B_m of eq. (3) stacked (m ny x nu)

  Index outputs() const { return a.cols(); }
  Index inputs() const { return b.cols(); }
  Index order_a() const { return a.cols() > 0 ? a.rows() / a.cols() : 0; }
  Index order_b() const { return a.cols() > 0 ? b.rows() / a.cols() : 0; }

  // Input i's extra delay: the leading blocks of B whose column i is zero, so that its Markov
  // blocks g_1..g_delay have column i zero (order_b() if all zero).
  Index input_delay(Index i) const {
    const Index ny_ = outputs(), mm = order_b();
    Index d = 0;
    for (; d < mm; ++d) {
      bool zero = true;
      for (Index r = 0; r < ny_; ++r) zero = zero && b(d * ny_ + r, i) == Scalar(0);
      if (!zero) break;
    }
    return d;
  }

  // The largest input delay (SISO: the leading zeros of b): the prediction horizon must exceed it.
  Index delay() const {
    Index d = 0;
    for (Index i = 0; i < inputs(); ++i) d = input_delay(i) > d ? input_delay(i) : d;
    return d;
  }

  Status check() const {
    if (a.size() < 1 || b.size() < 1) return Status::model_order;
    if (a.rows() % a.cols() != 0 || b.rows() % a.cols() != 0) return Status::channels;
    // A fixed n or m with dynamic channels: the stacked blocks must hold exactly n and m of them.
    if ((n != Dynamic && order_a() != n) || (m != Dynamic && order_b() != m)) return Status::bad_size;
    if (!a.allFinite()) return Status::a_not_finite;
    if (!b.allFinite()) return Status::b_not_finite;
    if ((b.array() == Scalar(0)).all()) return Status::b_all_zero;
    for (Index i = 0; i < inputs(); ++i)
      if (input_delay(i) == order_b()) return Status::unreachable;
    return Status::ok;
  }

  // Markov blocks g_1..g_len of A^-1 B (g_1 = B_1), stacked in g (len ny x nu): the response to a
  // unit pulse of each input, the block columns of G = A1^-1 B1 of eq. (18).
  // g_j = B_j - sum_{i < j} A_i g_{j-i}.
  template <class Out>
  void markov(Out& g) const {
    const Index ny_ = outputs(), nu_ = inputs(), nn = order_a(), mm = order_b();
    for (Index j = 0; j * ny_ < g.rows(); ++j)
      for (Index c = 0; c < nu_; ++c)
        for (Index r = 0; r < ny_; ++r) {
          Scalar y = j < mm ? b(j * ny_ + r, c) : Scalar(0);
          for (Index i = 0; i < nn && i < j; ++i)
            for (Index l = 0; l < ny_; ++l) y -= a(i * ny_ + r, l) * g((j - 1 - i) * ny_ + l, c);
          g(j * ny_ + r, c) = y;
        }
  }
};

}  // namespace ipilc
