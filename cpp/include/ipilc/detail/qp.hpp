// The QP of one constrained sample (conventions §10): minimise (V - V*)' W (V - V*) over the M_t moves
// V, W = G_t'Q_tG_t + S_t of eq. (22) and V* its unconstrained optimum, subject to the bounds at
// t..t+M_t-1. With P inputs V holds M_t P moves, time-major (entry j P + i: input i at t+j), and
// each input's bounds form a chain of their own (form()); W couples them. Solved by the dual active-set method of
// Goldfarb and Idnani (1983), started from V* with the Cholesky factor of W computed once per horizon length
// (Gains::full), in fixed-size workspace; bounded iterations, no heap, no exceptions.
#pragma once

#include <cmath>
#include <limits>
#include <type_traits>

#include "ipilc/constraints.hpp"

namespace ipilc {

// Which kinds of bound a sample's problem keeps. When the bounds admit no solution they are relaxed
// in this order: the increment bound v_max first, then the rate bound du_max; the amplitude bounds
// alone always admit one (u_min <= u_max).
enum class Kept : int { all = 0, no_increment = 1, amplitude = 2 };

// What solve() did: the kinds kept, the iterations (constraints added or dropped) and whether the
// method finished (false: its iteration bound was reached, or rounding made the problem look
// infeasible; the caller then falls back, see QpLimiter::bound).
struct QpOutcome {
  Kept kept = Kept::all;
  int iterations = 0;
  bool solved = true;
  bool untouched = false;  // V* broke no bound: V is V* as given, u(t,k) = u(t,k-1) + V*_0 needs no clamp
  bool soft = false;       // the output limits admitted no solution: the soft problem (OutputRows) was solved
};

// The output limits of one sample (conventions §10, output limits): the predicted outputs of the
// horizon, y_hat = f + G V (eq. 17: H + F of eqs. 19-20 and the Markov blocks G of eq. 18), rows r
// = 0..rows-1 each with its bounds lo_r <= y_hat_r <= hi_r (one may be infinite); only rows with a
// finite bound are given. g: row r of G over the moves V (time-major, as V). R: the most rows.
template <class Scalar, int R, int Width>
struct OutputRows;
template <class Scalar, int Width>
struct OutputRows<Scalar, 0, Width> {  // no room: input bounds only
  static constexpr Index rows = 0;
};
template <class Scalar, int R, int Width>
struct OutputRows {
  static constexpr int Cap = R == 0 ? 1 : R;  // (no rows at all: one unused)
  Eigen::Matrix<Scalar, Dynamic, Dynamic, Eigen::RowMajor, Cap, Width == Dynamic ? Dynamic : Width> g;
  Eigen::Matrix<Scalar, Dynamic, 1, Eigen::ColMajor, Cap, 1> f, lo, hi;
  Index rows = 0;
  // The soft problem's weights: rho per unit of violation (the exact penalty), eps its quadratic
  // part (SampleQp::soften). 0: not yet chosen for this sample.
  Scalar rho = 0, eps = 0;
};

// M: the control horizon, P: the inputs (either may be Dynamic). u_last, the inputs applied at the
// previous sample, is one value (SISO) or a pointer to P values, as is up0 of fallback().
// R: the most output rows (N ny with output limits; 0: input bounds only, no room for them).
template <class Scalar, int M = Dynamic, int P = 1, int R = 0>
class SampleQp {
 public:
  static constexpr int Width = times(M, P);  // moves
  // Variables (the moves, and a slack per output row in the soft problem), constraint sides.
  static constexpr int WidthX = R == 0 ? Width : (Width == Dynamic || R == Dynamic ? Dynamic : Width + R);
  static constexpr int Width2 = times(WidthX, 2);
  using Vec = Eigen::Matrix<Scalar, Dynamic, 1, Eigen::ColMajor, WidthX, 1>;
  using Mat = Eigen::Matrix<Scalar, Dynamic, Dynamic, Eigen::ColMajor, WidthX, WidthX>;
  using Flags = Eigen::Matrix<int, Dynamic, 1, Eigen::ColMajor, Width2, 1>;
  using Outputs = OutputRows<Scalar, R, Width>;
  using Sides = Eigen::Matrix<int, Dynamic, 1, Eigen::ColMajor, Width, 1>;
  using Chains = Eigen::Matrix<Scalar, P, 1>;  // one value per input

  // The warm start (conventions §10): the constraints active at the end of sample t-1's QP, as
  // sample t sees them (its moves shifted by one: the bound on u(t+j) that held then). solve() adds
  // those among the violated ones first, and writes the active set it ends with for sample t+1.
  // Only the order of the method's steps: the optimum is unique, so V is the same to rounding with
  // any hint or none, and the iterations are fewer. Per batch (Controller::begin_batch forgets it).
  struct Hint {
    // box[v]: side of the bound on move v alone, rate[v]: of u(t+j) - u(t+j-1) of its input; -1 none
    Sides box, rate;
    Index t = -1;  // the sample they are for; any other sample ignores them
    void reserve(Index moves) {
      box.setConstant(moves, -1);
      rate.setConstant(moves, -1);
      t = -1;
    }
  };

  // The iteration bound for nv = M_t P moves (Tolerances::qp_iterations).
  static int max_iterations(Index nv) { return int(Tolerances::qp_iterations * (nv + 1)); }

  // Workspace for control horizons up to Mmax and `inputs` inputs (P unless Dynamic; allocates only
  // when a size is Dynamic: construction time).
  // rows: the most output rows (0: none).
  void reserve(Index Mmax, Index inputs = P == Dynamic ? 1 : P, Index rows = 0) {
    np_ = inputs;
    const Index w = Mmax * inputs + rows;
    if constexpr (R != 0) {
      xo_.setZero(w);
      out_.g.setZero(rows, Mmax * inputs);
      for (auto* v : {&out_.f, &out_.lo, &out_.hi}) v->setZero(rows);
    }
    if constexpr (R != 0) out_.rows = 0;
    J_.setZero(w, w);
    R_.setZero(w, w);
    for (Vec* v : {&lo_,   &hi_, &dlo_, &dhi_, &ulo_, &uhi_, &elo_, &ehi_, &blo_,  &bhi_, &amin_,
                   &amax_, &du_, &vm_,  &up_,  &d_,   &z_,   &r_,   &mu_,  &rinv_, &xs_})
      v->setZero(w);
    for (Chains* v : {&u_last_, &placed_, &placed_u_, &carried_}) v->setZero(inputs);
    active_.setZero(w);
    state_.setZero(2 * w);
    no_hint_.reserve(Mmax * inputs);
  }

  // Minimises (V - V*)' W (V - V*) for the sample t: x holds V* on entry (its first M_t entries) and
  // V on return; J0 is L^-T for W = L L' (upper triangular, M_t x M_t); up[j] = u(t+j,k-1); u_last
  // = u(t-1,k), the input applied at the previous sample (0 at t = 0).
  // hint: the warm start (Hint), read for sample t and rewritten for t+1.
  template <class Last, class JMat, class XVec>
  QpOutcome solve(const Limits<Scalar>& c, Index t, Index Mt, const Scalar* up, const Last& u_last, const JMat& J0,
                  XVec& x, Hint& hint) {
    if constexpr (R != 0) nv_ = Mt * inputs();               // (the output rows' width; gather() sets it again)
    if (inside(c, t, Mt, up, u_last, x) && outputs_ok(x)) {  // the common case
      hint.t = -1;
      return QpOutcome{Kept::all, 0, true, true};
    }
    return solve_outside(c, t, Mt, up, u_last, J0, x, hint);
  }

  // solve() for a V* that inside() has already found to break a bound (QpLimiter::inside_fixed).
  template <class Last, class JMat, class XVec>
  QpOutcome solve_outside(const Limits<Scalar>& c, Index t, Index Mt, const Scalar* up, const Last& u_last,
                          const JMat& J0, XVec& x, Hint& hint) {
    const bool warm = hint.t == t;
    hint.t = -1;
    gather(c, t, Mt, up, u_last);
    Kept kept = Kept::all;
    form(kept);
    // A V* that breaks no bound beyond rounding is the unconstrained step, bit for bit: where the
    // bounds admit a solution, the method's first search finds nothing to add (0 iterations).
    if (!feasible()) {
      if (satisfied(x) && outputs_ok(x)) return QpOutcome{};
      kept = relax();
    }
    for (Index j = 0; j < nv_; ++j) xs_[j] = x[j];
    if constexpr (R != 0)
      if (out_.rows > 0) return solve_outputs(J0, x, hint, kept);
    int iterations = 0, before = 0;
    Run run = run_method(J0, x, iterations, warm ? &hint : nullptr, true);
    if (run == Run::retry) {  // the order of choice met a dependent constraint: again, most violated first
      for (Index j = 0; j < nv_; ++j) x[j] = xs_[j];
      before = iterations;
      iterations = 0;
      run = run_method(J0, x, iterations, nullptr, false);
    }
    const bool solved = run == Run::solved;
    if (solved) remember(hint, t + 1);
    return QpOutcome{kept, before + iterations, solved, false};
  }

  // The output rows of the next solve() (OutputRows): the caller fills them for sample t, rows = 0
  // for none.
  Outputs& outputs() { return out_; }
  const Outputs& outputs() const { return out_; }

  // V* keeps every output limit of the sample (OutputRows), to the rounding of the rows; true
  // without room for them.
  template <class XVec>
  bool outputs_ok(const XVec& x) const {
    if constexpr (R == 0)
      return (void)x, true;
    else
      return out_.rows == 0 || outputs_satisfied(x);
  }
  template <class XVec>
  bool outputs_satisfied(const XVec& x) const {
    for (Index r = 0; r < out_.rows; ++r)
      for (int side = 0; side < 2; ++side) {
        const Scalar s = output_slack(r, side, x, false);
        if (s < Scalar(0) && s < -output_allowance(r, side, x, false)) return false;
      }
    return true;
  }

  // solve() without a warm start.
  template <class Last, class JMat, class XVec>
  QpOutcome solve(const Limits<Scalar>& c, Index t, Index Mt, const Scalar* up, const Last& u_last, const JMat& J0,
                  XVec& x) {
    no_hint_.t = -1;
    return solve(c, t, Mt, up, u_last, J0, x, no_hint_);
  }

  // V* (x) keeps every bound of the sample exactly, each compared as clamp() would form it (so that
  // u(t,k-1) + V*_0 is inside sample t's interval as it stands): no branch per bound, no rows
  // formed; false for a non-finite V* that a bound could see.
  template <class Last, class XVec>
  static bool inside(const Limits<Scalar>& c, Index t, Index Mt, const Scalar* up, const Last& u_last, const XVec& x) {
    if (c.scalar()) return inside_strided<true>(c, t, Mt, up, u_last, x);  // one value per kind: no index
    return inside_strided<false>(c, t, Mt, up, u_last, x);
  }

  // inside() where the caller knows c.scalar() (Scalars): each kind's values read at j * stride,
  // every stride 0 when Scalars. Input by input, each its own chain (move j P + i).
  template <bool Scalars, class Last, class XVec>
  static bool inside_strided(const Limits<Scalar>& c, Index t, Index Mt, const Scalar* up, const Last& u_last,
                             const XVec& x) {
    bool ok = true;
    const bool rate = c.rate(), increment = c.increment();
    const Index at = Scalars ? 0 : t, np = P == Dynamic ? c.inputs() : P;
    const Index sa = Scalars ? 0 : c.stride(0), sb = Scalars ? 0 : c.stride(1), sd = Scalars ? 0 : c.stride(2),
                sv = Scalars ? 0 : c.stride(3);
    for (Index i = 0; i < np; ++i) {
      Scalar prev = last_of(u_last, i);
      const Scalar *a = c.from(0, at, i), *b = c.from(1, at, i), *du = c.from(2, at, i), *vm = c.from(3, at, i);
      for (Index j = 0; j < Mt; ++j) {
        const Index v = j * np + i;
        const Scalar u = up[v] + x[v];
        Scalar lo = a[j * sa], hi = b[j * sb];  // the interval of form(), max and min exact
        if (rate) {
          lo = larger(lo, prev - du[j * sd]);
          hi = smaller(hi, prev + du[j * sd]);
        }
        if (increment) {
          lo = larger(lo, up[v] - vm[j * sv]);
          hi = smaller(hi, up[v] + vm[j * sv]);
        }
        ok = ok & (u >= lo) & (u <= hi);
        prev = u;
      }
    }
    return ok;
  }

  // Where the applied input is clamped, and where a fallback input is put: first into the values
  // from which the kept bounds of the later samples of the horizon can still be met (B_0 of form():
  // the QP's solution is there up to its own rounding, which may leave it past that edge by more
  // than the next sample's chain allows), then into the interval the kept bounds of sample t itself
  // allow (the first link of the chain of feasible()), the amplitude range last: it holds exactly
  // even where a link is empty by rounding (feasible()). Where the first link and B_0 cross by
  // rounding, u ends past B_0's edge; by how much is kept for sample t+1, whose chain starts from
  // this u (form()).
  // Input i (0..P-1) of sample t.
  Scalar clamp(Scalar u, Index i = 0) {
    u = u < blo_[i] ? blo_[i] : (u > bhi_[i] ? bhi_[i] : u);
    u = u < ulo_[i] ? ulo_[i] : (u > uhi_[i] ? uhi_[i] : u);
    u = u < amin_[i] ? amin_[i] : (u > amax_[i] ? amax_[i] : u);
    placed_[i] = larger(Scalar(0), larger(u - bhi_[i], blo_[i] - u));
    placed_u_[i] = u;
    placed_t_ = t_;
    return u;
  }

  // Forget the last clamp: a new batch, or a sample whose input no clamp placed (V* inside).
  void forget() { placed_t_ = -2; }

  // The fallback of sample t (a lost measurement, an overflow, an unfinished QP): u(t,k-1) moved
  // into the bounds of sample t alone, relaxed as solve() relaxes them (the most relaxed input's).
  // up0: u(t,k-1), one value or a pointer to P.
  template <class Up, class Last>
  Kept fallback(const Limits<Scalar>& c, Index t, const Up& up0, const Last& u_last) {
    if constexpr (std::is_pointer_v<Up> || std::is_array_v<Up>)
      gather(c, t, 1, up0, u_last);
    else
      gather(c, t, 1, &up0, u_last);
    form(Kept::all);
    return relax();
  }

 private:
  static constexpr Scalar inf() { return std::numeric_limits<Scalar>::infinity(); }

  enum class Run { unfinished, solved, retry, infeasible };

  // The sample's QP with its output rows (OutputRows), after the input bounds were formed (and
  // relaxed where their chain admits no solution). First with the output limits hard: where the
  // method finds them infeasible (a violated row it can neither step to nor make room for by
  // dropping one), they admit no solution with the input bounds, and the soft problem is solved:
  //   minimise (V - V*)' W (V - V*) + sum_r (2 rho sigma_r + eps sigma_r^2), sigma >= 0,
  //   lo_r - sigma_r <= y_hat_r <= hi_r + sigma_r,
  // a slack per output row (its two sides cannot both break). That is the exact penalty with the
  // weight chosen per sample: where the limits can hold, the hard problem's solution is the soft
  // problem's for every rho above its largest multiplier, and it is the one returned; rho (soften)
  // only weighs the violations where they cannot. No warm start (the hint is for input rows).
  template <class JMat, class XVec>
  QpOutcome solve_outputs(const JMat& J0, XVec& x, Hint& hint, Kept kept) {
    hint.t = -1;
    ns_ = out_.rows;
    nx_ = nv_;
    for (Index j = 0; j < nv_; ++j) xo_[j] = x[j];
    int iterations = 0;
    Run run = dual_active_set<Dynamic, true>(J0, xo_, iterations, nullptr, false, false);
    const bool soft = run == Run::infeasible;
    if (soft) {
      soften(J0);
      nx_ = nv_ + ns_;
      for (Index j = 0; j < nv_; ++j) xo_[j] = xs_[j];
      int more = 0;
      run = dual_active_set<Dynamic, true>(J0, xo_, more, nullptr, false, true);
      iterations += more;
    }
    nx_ = nv_;
    for (Index j = 0; j < nv_; ++j) x[j] = xo_[j];
    return QpOutcome{kept, iterations, run == Run::solved, false, soft};
  }

  // The soft problem's weights, from the sample's own scales: w = 1 / max_j (W^-1)_jj (J0 J0' =
  // W^-1), the largest row entry |g| of G and the largest move |V*|: rho = 1e4 w (1 + |V*|) / |g|
  // per unit of an output's violation, against a cost of w |V|^2 for moving V, so that a violation
  // the moves could remove costs far more than the moves; eps = 1e-6 w / |g|^2 keeps the problem
  // strictly convex (the dual method needs it) and weighs a violation's square a millionth of the
  // moves' metric.
  template <class JMat>
  void soften(const JMat& J0) {
    Scalar winv = 0, gmax = 0, vmax = 0;
    for (Index j = 0; j < nv_; ++j) {
      Scalar d = 0;
      for (Index c = 0; c < nv_; ++c) d += J0(j, c) * J0(j, c);
      winv = larger(winv, d);
      vmax = larger(vmax, std::abs(xs_[j]));
    }
    for (Index r = 0; r < ns_; ++r)
      for (Index v = 0; v < nv_; ++v) gmax = larger(gmax, std::abs(out_.g(r, v)));
    const Scalar w = Scalar(1) / winv;
    out_.rho = Scalar(1e4) * w * (Scalar(1) + vmax) / gmax;
    out_.eps = Scalar(1e-6) * w / (gmax * gmax);
  }

  // Output row r's slack as a constraint of the method: side 0 y_hat_r + sigma_r - lo_r, side 1
  // hi_r - y_hat_r + sigma_r; sigma_r = x[nv + r] in the soft problem, else 0.
  template <class XVec>
  Scalar output_slack(Index r, int side, const XVec& x, bool soft) const {
    Scalar y = out_.f[r];
    for (Index v = 0; v < nv_; ++v) y += out_.g(r, v) * x[v];
    const Scalar sigma = soft ? x[nv_ + r] : Scalar(0);
    return side == 0 ? y - out_.lo[r] + sigma : out_.hi[r] - y + sigma;
  }
  // Its rounding allowance: a few ulps of the terms it is made of (an infinite bound: never violated).
  template <class XVec>
  Scalar output_allowance(Index r, int side, const XVec& x, bool soft) const {
    Scalar m =
        std::abs(out_.f[r]) + std::abs(side == 0 ? out_.lo[r] : out_.hi[r]) + (soft ? std::abs(x[nv_ + r]) : Scalar(0));
    for (Index v = 0; v < nv_; ++v) m += std::abs(out_.g(r, v) * x[v]);
    return Scalar(Tolerances::qp_slack) * std::numeric_limits<Scalar>::epsilon() * m;
  }

  // The full horizon with every loop's length known at compile time, else the general method.
  template <class JMat, class XVec>
  Run run_method(const JMat& J0, XVec& x, int& iterations, const Hint* hint, bool tiered) {
    if constexpr (Width != Dynamic)
      if (mt_ == M) return dual_active_set<Width, false>(J0, x, iterations, hint, tiered);
    return dual_active_set<Dynamic, false>(J0, x, iterations, hint, tiered);
  }

  // The number of moves: W at compile time, or nv_ = M_t P (W = Dynamic).
  template <int W>
  Index width() const {
    if constexpr (W == Dynamic)
      return nv_;
    else
      return W;
  }
  // The variables, J's size: the moves, or (Out) the moves and the soft problem's slacks (nx_).
  template <int W, bool Out>
  Index cols() const {
    if constexpr (Out)
      return nx_;
    else
      return width<W>();
  }
  Index inputs() const { return P == Dynamic ? np_ : Index(P); }

 public:
  // Input i's value of u_last, or of any per-input argument: one value (SISO), or a pointer to P.
  template <class Last>
  static Scalar last_of(const Last& u_last, Index i) {
    if constexpr (std::is_pointer_v<Last> || std::is_array_v<Last>)
      return u_last[i];
    else
      return (void)i, u_last;
  }

 private:
  // std::fmax and std::fmin as comparisons (inside(); the libm calls cost more than its whole
  // test); a is never NaN here (a bound, or a bound already combined), and a NaN b gives a, as
  // fmax(a, NaN) does. form() compares the same way, keeping each end's rounding error beside it.
  static Scalar larger(Scalar a, Scalar b) { return b > a ? b : a; }
  static Scalar smaller(Scalar a, Scalar b) { return b < a ? b : a; }
  // The Givens rotation taking (a, b) to (h, 0): c = a/h, s = b/h; returns h = sqrt(a^2 + b^2),
  // directly where the squares neither overflow nor lose precision to underflow, else std::hypot
  // (several times slower, and the common case never needs it).
  static Scalar givens(Scalar a, Scalar b, Scalar& c, Scalar& s) {
    const Scalar sq = a * a + b * b;
    constexpr Scalar small = std::numeric_limits<Scalar>::min() / std::numeric_limits<Scalar>::epsilon();
    const Scalar h = sq > small && sq < std::numeric_limits<Scalar>::max() ? std::sqrt(sq) : std::hypot(a, b);
    const Scalar inv = Scalar(1) / h;
    c = a * inv;
    s = b * inv;
    return h;
  }

  // The raw bounds of the rows j = 0..Mt-1 (samples t+j) of every input, and the previous batch's
  // inputs there.
  template <class Last>
  void gather(const Limits<Scalar>& c, Index t, Index Mt, const Scalar* up, const Last& u_last) {
    const Index np = inputs();
    mt_ = Mt;
    nv_ = Mt * np;
    for (Index i = 0; i < np; ++i) {
      u_last_[i] = last_of(u_last, i);
      // u(t-1,k) as the clamp of sample t-1 left it (not an input applied instead): its distance past
      // that sample's B_0 is part of this chain's rounding (form()).
      carried_[i] = t == placed_t_ + 1 && u_last_[i] == placed_u_[i] ? placed_[i] : Scalar(0);
    }
    t_ = t;
    for (Index j = 0; j < Mt; ++j)
      for (Index i = 0; i < np; ++i) {
        const Index v = j * np + i;
        amin_[v] = c.u_min(t + j, i);
        amax_[v] = c.u_max(t + j, i);
        du_[v] = c.du_max(t + j, i);
        vm_[v] = c.v_max(t + j, i);
        up_[v] = up[v];
      }
  }

  // The rows of the kept kinds in the moves V: a box lo_j <= V_j <= hi_j (amplitude, increment, and
  // the rate against u(t-1,k) at j = 0), a difference dlo_j <= V_j - V_{j-1} <= dhi_j (rate, j >= 1);
  // and the chain of the u(t+j,k) the bounds let the sample reach,
  //   I_0 = A_0 & [u_last -+ du_0],  I_j = A_j & (I_{j-1} -+ du_j),  A_j amplitude & increment:
  // the bounds admit a solution exactly when no I_j is empty (they couple neighbours only).
  // Beside each end of a link, a bound on its rounding error (elo_, ehi_): none for an amplitude
  // bound; for a sum a -+ b one rounding of |a| + |b| (not of the sum: a - b cancels to a value far
  // below its error), so eps (|u(t+j,k-1)| + v_max) for the increment bound, and for the rate bound
  // the previous end's error plus eps (|end| + du_max). At j = 0 the previous end is u(t-1,k) itself,
  // which the previous sample's clamp() put inside this sample's reach (its B_0) only to within the
  // rounding of that interval's ends, one more eps (|u(t-1,k)| + du_max), and the distance by which
  // that clamp left it past B_0 where its own first link crossed B_0 by rounding (carried_).
  // Input by input (form_chain): each input's bounds couple its own moves only.
  void form(Kept kept) {
    for (Index i = 0; i < inputs(); ++i) form_chain(i, kept);
  }

  // The rows and the chain of input i (moves v = j P + i; its previous move v - P).
  void form_chain(Index i, Kept kept) {
    const bool rate = kept != Kept::amplitude, increment = kept == Kept::all;
    const Scalar eps = std::numeric_limits<Scalar>::epsilon();
    const Index np = inputs();
    const Scalar u_last = u_last_[i];
    for (Index j = 0; j < mt_; ++j) {
      const Index v = j * np + i, w = v - np;  // w: the previous move of input i (j >= 1)
      Scalar a = amin_[v], b = amax_[v], ea = 0, eb = 0;
      if (increment) {
        const Scalar lo = up_[v] - vm_[v], hi = up_[v] + vm_[v], e = eps * (std::abs(up_[v]) + vm_[v]);
        if (lo > a) {  // larger(a, lo), and its error
          a = lo;
          ea = e;
        }
        if (hi < b) {
          b = hi;
          eb = e;
        }
      }
      Scalar ca = a, cb = b, eca = ea, ecb = eb;  // the chain's link
      if (rate) {
        const Scalar from_lo = j == 0 ? u_last : ulo_[w], from_hi = j == 0 ? u_last : uhi_[w];
        const Scalar lo = from_lo - du_[v], hi = from_hi + du_[v];
        const Scalar last = eps * (std::abs(u_last) + du_[v]) + carried_[i];  // j = 0
        if (lo > a) {
          ca = lo;
          eca = (j == 0 ? last : elo_[w]) + eps * (std::abs(from_lo) + du_[v]);
        }
        if (hi < b) {
          cb = hi;
          ecb = (j == 0 ? last : ehi_[w]) + eps * (std::abs(from_hi) + du_[v]);
        }
      }
      ulo_[v] = ca;
      uhi_[v] = cb;
      elo_[v] = eca;
      ehi_[v] = ecb;
      blo_[v] = a;  // A_j, made B_j below
      bhi_[v] = b;
      lo_[v] = (j == 0 ? ca : a) - up_[v];
      hi_[v] = (j == 0 ? cb : b) - up_[v];
      if (j > 0) {
        const Scalar step = up_[v] - up_[w];
        dlo_[v] = rate ? -du_[v] - step : -inf();
        dhi_[v] = rate ? du_[v] - step : inf();
      }
    }
    // The chain backwards: B_{Mt-1} = A_{Mt-1}, B_j = A_j & (B_{j+1} -+ du_{j+1}), the u(t+j,k) from
    // which the kept bounds of samples t+j+1.. of the horizon can still be met (clamp()).
    if (rate)
      for (Index j = mt_ - 2; j >= 0; --j) {
        const Index v = j * np + i, w = v + np;
        blo_[v] = larger(blo_[v], blo_[w] - du_[w]);
        bhi_[v] = smaller(bhi_[v], bhi_[w] + du_[w]);
      }
  }

  // The rows formed with every kind kept (form(Kept::all)), relaxed in the order of Kept until the
  // chain admits a solution: v_max first, then du_max; the amplitude bounds alone always do. Input
  // by input: only an input whose own chain admits none is relaxed. Returns the most relaxed kind.
  Kept relax() {
    Kept most = Kept::all;
    for (Index i = 0; i < inputs(); ++i) {
      Kept kept = Kept::all;
      while (!feasible_chain(i) && kept != Kept::amplitude) form_chain(i, kept = Kept(int(kept) + 1));
      if (int(kept) > int(most)) most = kept;
    }
    return most;
  }

  // No link of the chain is empty beyond rounding. A link of zero width (a rate bound meeting an
  // increment bound exactly, as when both held at the same samples of the previous batch) can come
  // out empty by an ulp; that is no reason to relax a bound over the whole horizon. An empty link
  // whose ends cross by no more than twice their rounding errors (form()) is feasible; the QP's own
  // allowance (satisfied) then ignores a violation of that size, and clamp() puts u(t,k) at an end,
  // inside the amplitude range. Ends made of amplitude bounds alone have no error: compared exactly.
  bool feasible() const {
    for (Index v = 0; v < nv_; ++v)
      if (!link(v)) return false;
    return true;
  }
  bool feasible_chain(Index i) const {
    for (Index j = 0; j < mt_; ++j)
      if (!link(j * inputs() + i)) return false;
    return true;
  }
  bool link(Index v) const {  // NaN: false
    return ulo_[v] <= uhi_[v] || ulo_[v] - uhi_[v] <= Scalar(Tolerances::qp_crossing) * (elo_[v] + ehi_[v]);
  }

  // V breaks no kept bound beyond rounding: a violation below allowance() is the rounding of
  // u(t+j,k-1) + V_j itself (a V* of 1e-17 at a sample sitting on its bound), which the final clamp
  // removes; the QP would only move V by as much.
  template <class XVec>
  bool satisfied(const XVec& x) const {
    for (Index i = 0; i < 2 * nv_ - inputs(); ++i)
      for (int side = 0; side < 2; ++side) {
        const Scalar s = slack(i, side, x);
        if (s < Scalar(0) && s < -allowance(i, side, x)) return false;
      }
    return true;
  }

  // Constraint (row i, side): rows 0..nv-1 the box on V_i, rows nv..2nv-P-1 the difference
  // V_k - V_{k-P} of one input's neighbouring moves, k = i - nv + P; side 0 the lower bound
  // (n'V >= b), side 1 the upper (-n'V >= -b).
  template <int W = Dynamic, class XVec>
  Scalar slack(Index i, int side, const XVec& x) const {
    const Index nv = width<W>(), np = inputs();
    if (i < nv) return side == 0 ? x[i] - lo_[i] : hi_[i] - x[i];
    const Index k = i - nv + np;
    const Scalar diff = x[k] - x[k - np];
    return side == 0 ? diff - dlo_[k] : dhi_[k] - diff;
  }

  // The rounding allowance of a slack: a few ulps of the inputs it is made of, u(t+j,k-1) + V_j
  // and its bound (an infinite bound is never violated, and allows nothing).
  template <int W = Dynamic, class XVec>
  Scalar allowance(Index i, int side, const XVec& x) const {
    const Scalar eps = std::numeric_limits<Scalar>::epsilon();
    const Index nv = width<W>(), np = inputs();
    if (i < nv)
      return Scalar(Tolerances::qp_slack) * eps *
             (std::abs(x[i]) + std::abs(up_[i]) + std::abs(side == 0 ? lo_[i] : hi_[i]));
    const Index k = i - nv + np;
    return Scalar(Tolerances::qp_slack) * eps *
           (std::abs(x[k]) + std::abs(x[k - np]) + std::abs(up_[k]) + std::abs(up_[k - np]) +
            std::abs(side == 0 ? dlo_[k] : dhi_[k]));
  }

  // The active set at the end, as sample t+1 sees it: the bound on u(t+j) is its row j-1; the rate
  // bound between u(t) and u(t+1) becomes its bound against u_last, part of its box row 0. (Move v
  // then is move v + P now.)
  void remember(Hint& hint, Index next) const {
    const Index nv = nv_, np = inputs();
    for (Index v = 0; v + np < nv; ++v) {
      hint.box[v] = state_[v + np];
      hint.rate[v] = v < np ? -1 : state_[nv + v];  // row nv + v: u(t+j+1) - u(t+j) of its input
    }
    for (Index i = 0; i < np && np < nv; ++i)
      if (hint.box[i] < 0) hint.box[i] = state_[nv + i];
    for (Index v = nv - np; v < nv; ++v) hint.box[v] = hint.rate[v] = -1;
    hint.t = next;
  }

  // The method's rows: the input rows (slack, allowance), then with Out the output rows and (soft)
  // sigma_r >= 0 (side 1 of those: no bound).
  template <int W, bool Out, class XVec>
  Scalar row_slack(Index i, int side, const XVec& x, bool soft) const {
    if constexpr (Out) {
      const Index inner = 2 * nv_ - inputs();
      if (i >= inner + ns_) return side == 0 ? x[nv_ + i - inner - ns_] : inf();
      if (i >= inner) return output_slack(i - inner, side, x, soft);
    }
    return slack<W>(i, side, x);
  }
  template <int W, bool Out, class XVec>
  Scalar row_allowance(Index i, int side, const XVec& x, bool soft) const {
    if constexpr (Out) {
      const Index inner = 2 * nv_ - inputs();
      if (i >= inner + ns_)
        return Scalar(Tolerances::qp_slack) * std::numeric_limits<Scalar>::epsilon() *
               std::abs(x[nv_ + i - inner - ns_]);
      if (i >= inner) return output_allowance(i - inner, side, x, soft);
    }
    return allowance<W>(i, side, x);
  }

  // The method stuck (no primal step, nothing to drop): see dual_active_set. rounding: with output
  // rows hard, p's violation is within the rounding of the active rows it depends on (rounding_only).
  template <bool Out>
  static Run stuck(bool soft, bool worst, bool rounding) {
    if (Out && !soft) return worst && rounding ? Run::solved : Run::infeasible;
    return worst ? Run::solved : Run::retry;
  }
  // p depends on the q active rows, its normal sum_i r_i n_i (r = R^-1 d, as dual_active_set left
  // it): its violation is their rounding, not a proof of infeasibility, when it is within its own
  // allowance plus |r_i| times each active row's (degenerate problems: more tight rows than moves).
  template <int W, bool Out, class XVec>
  bool rounding_only(Index p, int ps, Index q, const XVec& x, bool soft) const {
    Scalar allow = row_allowance<W, Out>(p, ps, x, soft);
    for (Index i = 0; i < q; ++i)
      allow += std::abs(r_[i]) * row_allowance<W, Out>(Index(active_[i] / 2), active_[i] % 2, x, soft);
    return -row_slack<W, Out>(p, ps, x, soft) <= allow;
  }

  // d = J'n over the variables (cols): the input rows (project), an output row's normal (+-g_r over
  // V, and +e_sigma_r in the soft problem), or sigma_r >= 0's e_sigma_r.
  template <int W, bool Out>
  void project(Index i, int side, bool soft) {
    if constexpr (Out) {
      const Index inner = 2 * nv_ - inputs(), nx = nx_;
      if (i >= inner) {
        const Index r = i - inner < ns_ ? i - inner : i - inner - ns_;
        const bool row = i - inner < ns_;
        const Scalar sign = side == 0 ? Scalar(1) : Scalar(-1);
        for (Index c = 0; c < nx; ++c) {
          if (!row) {
            d_[c] = J_(nv_ + r, c);
            continue;
          }
          Scalar acc = 0;
          for (Index v = 0; v < nv_; ++v) acc += J_(v, c) * out_.g(r, v);
          d_[c] = sign * acc + (soft ? J_(nv_ + r, c) : Scalar(0));
        }
        return;
      }
      project_inputs<Dynamic>(i, side, nx);
      return;
    }
    project_inputs<W>(i, side, width<W>());
  }

  // d = J'n for the normal n of constraint (i, side): +-e_i (box) or +-(e_k - e_{k-P}) (difference),
  // so each entry is one or two entries of J (O(nv), not a product); over J's first nx columns.
  template <int W>
  void project_inputs(Index i, int side, Index nx) {
    const Index nv = width<W>(), np = inputs();
    const Scalar sign = side == 0 ? Scalar(1) : Scalar(-1);
    if (i < nv) {
      for (Index c = 0; c < nx; ++c) d_[c] = sign * J_(i, c);
    } else {
      const Index k = i - nv + np;
      for (Index c = 0; c < nx; ++c) d_[c] = sign * (J_(k, c) - J_(k - np, c));
    }
  }

  // Goldfarb-Idnani: from the unconstrained optimum, add the most violated constraint, stepping in
  // the primal (along z) and the dual (multipliers mu), dropping an active constraint whose
  // multiplier would turn negative; J'N = [R; 0] is kept by Givens rotations (N: the active
  // normals), so that G^-1 = J J' is never refactored.
  // tiered: the order of choice below; else the most violated first (the plain rule).
  // Out: with the output rows (solve_outputs; soft: with their slacks, the soft problem), rows
  // 2 nv - P .. of the constraints: the output rows, then (soft) sigma_r >= 0.
  template <int W, bool Out, class JMat, class XVec>
  Run dual_active_set(const JMat& J0, XVec& x, int& iterations, const Hint* hint, bool tiered, bool soft = false) {
    const Index nv = width<W>(), np = inputs(), nx = cols<W, Out>(), inner = 2 * nv - np;
    const Index ns = Out ? ns_ : 0, rows = inner + ns + (soft ? ns : 0);
    for (Index i = 0; i < rows; ++i) state_[i] = -1;  // -1 inactive, else the active side
    Index q = 0;
    if (!Out || !soft) {
      J_.topLeftCorner(nv, nv) = J0.topLeftCorner(nv, nv);
    } else if constexpr (Out) {  // at V = V*, sigma = 0, every sigma_r >= 0 active: J = [0 J0; I/sqrt(eps) 0], R =
                                 // I/sqrt(eps)
      const Scalar c = Scalar(1) / std::sqrt(out_.eps);
      J_.topLeftCorner(nx, nx).setZero();
      J_.block(0, ns, nv, nv) = J0.topLeftCorner(nv, nv);
      R_.topLeftCorner(ns, ns).setZero();
      for (Index r = 0; r < ns; ++r) {
        J_(nv + r, r) = c;
        R_(r, r) = c;
        rinv_[r] = Scalar(1) / c;
        mu_[r] = out_.rho;  // the slack's cost rho at sigma = 0 (with eps sigma^2 / 2: the objective's 1/2 scale)
        active_[r] = int(2 * (inner + ns + r));
        state_[inner + ns + r] = 0;
        x[nv + r] = 0;
      }
      q = ns;
    }
    const int limit = max_iterations(nx);
    for (;;) {
      // The constraint to add: any violated one is a valid choice of the method. Taken in tiers,
      // each the most violated of its own: those the hint names (they held at the previous
      // sample), then the bounds on one move (amplitude, increment), then the rate bounds between
      // moves; the rate rows are the ones the method most often adds and then drops again.
      // (The plain rule's pick, pa, is kept beside: see the dependent case below.)
      Index p = -1, pa = -1;
      int ps = 0, pas = 0, tier = 3;
      Scalar worst = 0, worst_all = 0;
      for (Index i = 0; i < rows; ++i) {
        if (state_[i] >= 0) continue;
        const int hs = hint && i < inner ? (i < nv ? hint->box[i] : hint->rate[i - nv + np]) : -1;
        for (int side = 0; side < 2; ++side) {
          const Scalar s = row_slack<W, Out>(i, side, x, soft);
          if (!(s < Scalar(0)) || !(s < -row_allowance<W, Out>(i, side, x, soft))) continue;
          const int ti = !tiered ? 0 : (side == hs ? 0 : (i < nv ? 1 : 2));
          if (ti < tier || (ti == tier && s < worst)) {
            tier = ti;
            worst = s;
            p = i;
            ps = side;
          }
          if (s < worst_all) {
            worst_all = s;
            pa = i;
            pas = side;
          }
        }
      }
      if (p < 0) return Run::solved;
      Scalar added = 0;  // the multiplier of p
      for (;;) {
        if (++iterations > limit) return Run::unfinished;
        project<W, Out>(p, ps, soft);
        Scalar zn = 0, dn = 0;  // z'n = |d(q..)|^2 >= 0, and |d|^2
        for (Index c = 0; c < nx; ++c) {
          const Scalar dc2 = d_[c] * d_[c];
          dn += dc2;
          if (c >= q) zn += dc2;
        }
        for (Index row = 0; row < nx; ++row) {  // z = J(:, q..) d(q..): the step in the primal
          Scalar acc = 0;
          for (Index c = q; c < nx; ++c) acc += J_(row, c) * d_[c];
          z_[row] = acc;
        }
        for (Index row = q - 1; row >= 0; --row) {  // r = R^-1 d(0..q): the step in the dual
          Scalar acc = d_[row];
          for (Index c = row + 1; c < q; ++c) acc -= R_(row, c) * r_[c];
          r_[row] = acc * rinv_[row];  // 1 / R(row, row): formed by add(), again by remove() where it changed
        }
        // The active multiplier that reaches zero first: the least mu_i / r_i over r_i > 0, compared
        // as mu_i r_b < mu_b r_i, so that no division waits on r unless the drop is taken.
        Index drop = -1;
        Scalar mb = 0, rb = 0;
        for (Index i = 0; i < q; ++i)
          if (r_[i] > Scalar(0) && (drop < 0 || mu_[i] * rb < mb * r_[i])) {
            drop = i;
            mb = mu_[i];
            rb = r_[i];
          }
        const Scalar eps = std::numeric_limits<Scalar>::epsilon();
        const Scalar t2 =
            zn > Scalar(Tolerances::qp_step) * eps * eps * dn ? -row_slack<W, Out>(p, ps, x, soft) / zn : inf();
        // Neither the primal nor the dual can move: p depends on the active constraints. The bounds
        // admit a solution (feasible() held), so its violation is the rounding of those constraints
        // (a link of the chain of zero width, rate and increment both tight). If p is the most
        // violated of all, every bound holds to within it: x is the solution. Otherwise (the order
        // of choice picked it before a worse one) that does not follow: the caller runs the method
        // again by the plain rule. With output rows hard (Out, not soft) the bounds are not known to
        // admit a solution: this is the method's proof that they admit none (Goldfarb and Idnani,
        // 1983), and the soft problem is solved instead.
        // (Out, hard: unless the violation is only the rounding of the rows p depends on.)
        if (drop < 0 && t2 == inf())
          return stuck<Out>(soft, p == pa && ps == pas, Out && !soft && rounding_only<W, Out>(p, ps, q, x, soft));
        bool full = t2 != inf() && (drop < 0 || t2 * rb <= mb);  // t2 <= t1 = mu_b / r_b: p joins the set
        Scalar step = t2;
        if (!full) {
          step = mb / rb;         // t1
          if (!(step < inf())) {  // t1 overflowed: no multiplier reaches zero
            if (t2 == inf())
              return stuck<Out>(soft, p == pa && ps == pas, Out && !soft && rounding_only<W, Out>(p, ps, q, x, soft));
            full = true;
            step = t2;
          }
        }
        if (t2 != inf())
          for (Index c = 0; c < nx; ++c) x[c] += step * z_[c];
        for (Index i = 0; i < q; ++i) mu_[i] -= step * r_[i];
        added += step;
        if (full) {
          add<W, Out>(q, d_);
          active_[q] = int(2 * p + ps);
          mu_[q] = added;
          state_[p] = ps;
          ++q;
          break;
        }
        remove<W, Out>(q, drop);  // partial step: drop, then try p again
        --q;
      }
    }
  }

  // d = J'n of the new constraint: rotate J's columns q..nv-1 so that d(q+1..) = 0; R gets column q.
  template <int W, bool Out, class DVec>
  void add(Index q, DVec& d) {
    const Index nv = cols<W, Out>();
    for (Index j = nv - 1; j > q; --j) {
      const Scalar a = d[j - 1], b = d[j];
      if (b == Scalar(0)) continue;
      Scalar c, s;
      d[j - 1] = givens(a, b, c, s);
      d[j] = 0;
      for (Index i = 0; i < nv; ++i) {
        const Scalar ji = J_(i, j - 1), jj = J_(i, j);
        J_(i, j - 1) = c * ji + s * jj;
        J_(i, j) = -s * ji + c * jj;
      }
    }
    for (Index i = 0; i < nv; ++i) R_(i, q) = d[i];  // d(q+1..) = 0 after the rotations
    rinv_[q] = Scalar(1) / d[q];
  }

  // Drops active constraint l of q: R loses column l and is made triangular again by rotations of
  // its rows, applied to J's columns alike.
  template <int W, bool Out>
  void remove(Index q, Index l) {
    const Index nv = cols<W, Out>();
    const int gone = active_[l];
    state_[gone / 2] = -1;
    for (Index i = l; i + 1 < q; ++i) {
      active_[i] = active_[i + 1];
      mu_[i] = mu_[i + 1];
      R_.col(i).head(q) = R_.col(i + 1).head(q);
    }
    for (Index i = l; i + 1 < q; ++i) {
      const Scalar a = R_(i, i), b = R_(i + 1, i);
      if (b == Scalar(0)) continue;
      Scalar c, s;
      givens(a, b, c, s);
      for (Index k = i; k + 1 < q; ++k) {
        const Scalar ri = R_(i, k), rj = R_(i + 1, k);
        R_(i, k) = c * ri + s * rj;
        R_(i + 1, k) = -s * ri + c * rj;
      }
      for (Index r = 0; r < nv; ++r) {
        const Scalar ji = J_(r, i), jj = J_(r, i + 1);
        J_(r, i) = c * ji + s * jj;
        J_(r, i + 1) = -s * ji + c * jj;
      }
    }
    for (Index i = l; i + 1 < q; ++i) rinv_[i] = Scalar(1) / R_(i, i);
    R_.col(q - 1).head(q).setZero();
  }

  Mat J_, R_;
  Vec lo_, hi_, dlo_, dhi_, ulo_, uhi_, elo_, ehi_;  // the rows of form(), the chain, its errors
  Vec blo_, bhi_;                                    // the chain backwards (form(), clamp())
  Vec amin_, amax_, du_, vm_, up_;                   // gather(): raw bounds and u(t+j,k-1)
  Vec d_, z_, r_, mu_, rinv_;                        // the method's vectors; rinv_[i]: 1 / R(i, i), i < q
  Vec xs_;                                           // V*, kept for a second run (dual_active_set's retry)
  struct NoRoom {};
  std::conditional_t<R != 0, Vec, NoRoom> xo_;  // V and the slacks (solve_outputs)
  Outputs out_;                                 // the sample's output rows (outputs())
  Index ns_ = 0, nx_ = 0;                       // output rows; the variables of the method (solve_outputs)
  Flags active_, state_;                        // active_: 2 row + side of each active constraint
  // Moves per input, moves, inputs (P unless Dynamic); this sample, and the one whose clamp placed_ describes.
  Index mt_ = 0, nv_ = 0, np_ = P == Dynamic ? 1 : P, t_ = 0, placed_t_ = -2;
  // Per input: u(t-1,k); the last clamp: how far past its B_0 it left u (placed_u_), and what this
  // sample's chain carries of it.
  Chains u_last_ = Chains::Zero(P == Dynamic ? 1 : P), placed_ = u_last_, placed_u_ = u_last_, carried_ = u_last_;
  Hint no_hint_;  // solve() without one
};

}  // namespace ipilc
