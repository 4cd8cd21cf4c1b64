// The CARIMA model A(q^-1) y = B(q^-1) u + w of eqs. (1)-(3): constant description.
#pragma once

#include <cmath>

#include "ipilc/types.hpp"

namespace ipilc {

template <class Scalar, int n = Dynamic, int m = Dynamic>
struct Carima {
  using Sz = Sizes<Scalar, n, m, 1, 1>;
  typename Sz::VecA a;  // a1..an of eq. (2); the leading 1 of A is implied
  typename Sz::VecB b;  // b1..bm of eq. (3)

  Index order_a() const { return a.size(); }
  Index order_b() const { return b.size(); }

  // Extra input delay: the leading zeros of b, so that g_1..g_delay = 0 (b.size() if all zero).
  Index delay() const {
    Index d = 0;
    while (d < b.size() && b[d] == Scalar(0)) ++d;
    return d;
  }

  Status check() const {
    if (a.size() < 1 || b.size() < 1) return Status::model_order;
    if (!a.allFinite()) return Status::a_not_finite;
    if (!b.allFinite()) return Status::b_not_finite;
    if ((b.array() == Scalar(0)).all()) return Status::b_all_zero;
    return Status::ok;
  }

  // Markov parameters g_1..g_len of B/A (g_1 = b1): the response to a unit pulse u(0) = 1,
  // i.e. the columns of G = A1^-1 B1 of eq. (18). g(j-1) = y(j).
  template <class Out>
  void markov(Out& g) const {
    for (Index j = 0; j < g.size(); ++j) {
      Scalar y = j < b.size() ? b[j] : Scalar(0);
      for (Index i = 0; i < a.size() && i < j; ++i) y -= a[i] * g[j - 1 - i];
      g[j] = y;
    }
  }
};

}  // namespace ipilc
