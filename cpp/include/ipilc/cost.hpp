// What a controller of given sizes costs, from the sizes alone, so that a host can refuse a setup or
// a run, or say how long it takes, before it starts (firmware_sim, the Python package). Work is
// counted in multiply-adds to its leading terms (a small factor off the instructions); values are
// what Gains::compute allocates with dynamic sizes (fixed sizes hold them from compile time).
#pragma once

#include "ipilc/types.hpp"

namespace ipilc {

// Work past which a host says how long it takes (Python) or refuses it (firmware_sim): about 10 s
// at the 2e9 multiply-adds a second a PC core reaches on these loops (firmware_sim, one batch of
// T = N = 1000, M = 10: 3.3e9 in 1.3 s).
constexpr double long_work = 2e10;

struct Cost {
  double values = 0;  // Scalars allocated
  double work = 0;    // multiply-adds
};

// Setup: Gains::compute for h = 1..min(N, T). Its values: g, k, cy, cv, and with full (QpLimiter)
// every row of K_t, their folds and J. Its work per h, M_t = min(M, h), eqs. (18)-(22): Q_t G_t
// (h^2 M_t), G_t'Q_t G_t (h M_t^2), the Cholesky factor (M_t^3 / 3), the folds ((n + m - 1) h), and
// with full K_t (2 h M_t^2) and its folds ((n + m - 1) h M_t). With ny outputs and nu inputs
// (docs/mimo.md) the rows are h ny, the moves M_t nu, nu columns are folded (n ny + (m - 1) nu
// each), and nu right-hand sides are solved with the factor; ny = nu = 1 is the count above.
inline Cost setup_cost(Index n, Index m, Index N, Index M, Index T, bool full, Index ny = 1, Index nu = 1) {
  const Index H = N < T ? N : T;
  const double rows = double(H), MM = double(M), p = double(ny), q = double(nu);
  const double folds = ny == 1 && nu == 1 ? double(n + m - 1) : double(n * ny + (m - 1) * nu);
  Cost c;
  c.values =
      ny == 1 && nu == 1 ? rows + rows * rows + folds * rows : rows * p * q + rows * p * rows * q + folds * rows * q;
  // with full, K_t's every row (rows p x rows M q), their folds and J (rows M q x M q)
  if (full) c.values += rows * p * rows * MM * q + folds * rows * MM * q + rows * MM * q * MM * q;
  for (Index h = 1; h <= H; ++h) {
    const double hh = double(h) * p, Mh = double(h < M ? h : M) * q;
    c.work += hh * hh * Mh + hh * Mh * Mh + Mh * Mh * Mh / 3 + folds * hh * q + (q - 1) * Mh * Mh;
    if (full) c.work += 2 * hh * Mh * Mh + folds * hh * Mh;
  }
  return c;
}

// One step at most (N_t = N): eq. (23)'s dot products (N + n + m - 1; with ny outputs and nu inputs
// nu of them, N ny + n ny + (m - 1) nu each); with bounds (QpLimiter), V* of all M nu moves (M
// times that) and the sample QP at its iteration bound (Tolerances::qp_iterations (M nu + 1)), each
// iteration about 4 (M nu)^2 (its search, the step z = J d and the factor's update), run twice at
// most (with the relaxation tiers, then without).
inline double step_cost(Index n, Index m, Index N, Index M, bool bounded, Index ny = 1, Index nu = 1) {
  const double row = ny == 1 && nu == 1 ? double(N + n + m - 1) : double(nu * (N * ny + n * ny + (m - 1) * nu));
  if (!bounded) return row;
  const double MM = double(M), nv = double(M * nu);
  return MM * row + 2.0 * Tolerances::qp_iterations * (nv + 1) * 4 * nv * nv;
}

}  // namespace ipilc
