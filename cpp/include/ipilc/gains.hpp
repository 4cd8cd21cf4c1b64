// The tuning (Q, S) and the gains computed from it once: eqs. (18)-(23) folded per horizon length.
#pragma once

#include <Eigen/Cholesky>
#include <cmath>
#include <type_traits>

#include "ipilc/model.hpp"

namespace ipilc {

// Constant tuning: weights of the cost (21). Q is N x N, S is M x M; Q_t, S_t are their leading
// blocks. With ny outputs and nu inputs, Q is N ny square and S M nu square, time-major (block
// (i, j) of Q weighs the outputs at t+1+i and t+1+j). gamma in (0, 1] scales the increment the law of eq. (23) computes
// before it is applied, u(t,k) = u(t,k-1) + gamma v(t,k) (eq. 9 at gamma = 1, the paper): slower learning, less noise.
template <class Scalar, int N = Dynamic, int M = Dynamic, int ny = 1, int nu = 1>
struct Tuning {
  using Sz = Sizes<Scalar, 1, 1, N, M, ny, nu>;
  typename Sz::MatQ Q;
  typename Sz::MatS S;
  Scalar gamma = Scalar(Defaults::gamma);
};

namespace detail {

template <class Mat>
bool symmetric_positive_definite(const Mat& A) {
  using Scalar = typename Mat::Scalar;
  if (A.rows() != A.cols() || A.rows() < 1 || !A.allFinite()) return false;
  const Scalar tol =
      Scalar(Tolerances::symmetry) * Eigen::NumTraits<Scalar>::epsilon() * (Scalar(1) + A.cwiseAbs().maxCoeff());
  if (((A - A.transpose()).cwiseAbs().array() > tol).any()) return false;
  Eigen::LLT<Eigen::Matrix<Scalar, Mat::RowsAtCompileTime, Mat::ColsAtCompileTime>> llt(A);
  return llt.info() == Eigen::Success;
}

}  // namespace detail

// J = L^-T for W = L L' (the QP's metric, conventions §10), from W's Cholesky factor; J is W's size.
template <class Llt, class Out>
void inverse_factor(const Llt& llt, Out&& J) {
  J.setIdentity();
  llt.matrixL().solveInPlace(J);  // L^-1
  J.transposeInPlace();
}

// What the constrained step needs beyond the first row (QpLimiter, conventions §10):
// for N_t = h, block h-1 (its columns from (h-1) M nu) holds every row of K_t (stored transposed:
// column j of the block is row j, move j of V, time-major: h ny entries), the free response folded
// into each row (n ny and (m-1) nu entries a column), and J = L^-T for G_t'Q_tG_t + S_t = L L'
// (M_t nu square, eq. 22), so that
//   V*_j = k_j . (r - H) - cy_j . dy_past - cv_j . v_past
// is the unconstrained optimum of all M_t nu moves and the QP (detail/qp.hpp) starts from it.
template <class Scalar, int n, int m, int N, int M, int ny = 1, int nu = 1>
struct FullGains {
  using Sz = Sizes<Scalar, n, m, N, M, ny, nu>;
  typename Sz::StackK k;
  typename Sz::StackY cy;
  typename Sz::StackV cv;
  typename Sz::StackJ J;
  Index M_ = 0;  // the control horizon: block h-1 starts at row (h-1) M_ nu
};
struct NoFullGains {};

// Gains computed once from the model and the tuning. For horizon length h = N_t, input i (column
// (h-1) nu + i; SISO: column h-1):
//   v_i(t,k) = k_h,i . (r(t+1..t+h) - H) - cy_h,i . dy_past - cv_h,i . v_past          eq. (23)
// where k_h,i is row i of K_t of eq. (22) (its first nu rows are the moves applied now), and the
// free response F = Fy dy_past + Fv v_past (eq. 19: F = A1^-1 (B0 v_past - A0 dy_past)) is folded
// in: cy_h,i = Fy' k_h,i, cv_h,i = Fv' k_h,i. dy_past = [dy(t), .., dy(t-n+1)], v_past = [v(t-1),
// .., v(t-m+1)], stacked time-major (ny and nu values a sample).
// Full: room for the constrained step's gains (full), computed when compute() is asked for them.
template <class Scalar, int n = Dynamic, int m = Dynamic, int N = Dynamic, int M = Dynamic, bool Full = false,
          int ny = 1, int nu = 1>
struct Gains {
  using Sz = Sizes<Scalar, n, m, N, M, ny, nu>;
  using Model = Carima<Scalar, n, m, ny, nu>;
  using TuningT = Tuning<Scalar, N, M, ny, nu>;
  typename Sz::VecN g;    // Markov blocks g_1..g_N, eq. (18), stacked (N ny x nu)
  typename Sz::GainK k;   // column (h-1) nu + i: row i of K_t for N_t = h, zero below row h ny
  typename Sz::GainY cy;  // column (h-1) nu + i: weights of dy_past
  typename Sz::GainV cv;  // column (h-1) nu + i: weights of v_past
  std::conditional_t<Full, FullGains<Scalar, n, m, N, M, ny, nu>, NoFullGains> full;
  // Whether G over the M moves has full column rank by the model's structure: every move of every
  // input reaches an output within N samples, N >= M + the largest input delay (docs/mimo.md).
  bool full_rank = false;

  // The prediction horizon N the gains were set up for (their rows hold min(N, T) samples).
  static Index horizon(const TuningT& tuning, Index ny_) { return tuning.Q.rows() / ny_; }

  // The rules on the model and the tuning, without computing anything: the cheap part of compute().
  static Status check(const Model& model, const TuningT& tuning) {
    const Status ms = model.check();
    if (ms != Status::ok) return ms;
    const Index p = model.outputs(), q = model.inputs();
    if (tuning.Q.rows() % p != 0 || tuning.S.rows() % q != 0 || tuning.Q.rows() < 1 || tuning.S.rows() < 1)
      return p == 1 && q == 1 ? Status::horizon : Status::channels;
    const Index NN = tuning.Q.rows() / p, MM = tuning.S.rows() / q;
    if (NN < 1 || MM < 1 || MM > NN || NN > max_N || MM > max_M) return Status::horizon;
    // A fixed N or M with dynamic channels: Q and S sized at run time must hold exactly N and M samples.
    if ((N != Dynamic && NN != N) || (M != Dynamic && MM != M)) return Status::bad_size;
    if (tuning.Q.cols() != tuning.Q.rows() || tuning.S.cols() != tuning.S.rows()) return Status::bad_size;
    if (!detail::symmetric_positive_definite(tuning.Q)) return Status::q_not_spd;
    if (!detail::symmetric_positive_definite(tuning.S)) return Status::s_not_spd;
    if (NN <= model.delay()) return Status::delay;
    if (!(tuning.gamma > Scalar(0) && tuning.gamma <= Scalar(1))) return Status::learning_gain;  // NaN too
    return Status::ok;
  }

  // Fills every member for the horizon lengths h = 1..min(N, limit): a batch of T samples needs
  // h <= T only (N_t = min(N, T - t)), so horizons beyond T cost nothing. Allocates only when a
  // size is Dynamic (construction time).
  // with_full (Full only): also the constrained step's gains (FullGains).
  Status compute(const Model& model, const TuningT& tuning, Index limit = max_N, bool with_full = false) {
    const Status cs = check(model, tuning);
    if (cs != Status::ok) return cs;
    const Index p = model.outputs(), q = model.inputs();
    const Index nn = model.order_a(), mm = model.order_b();
    const Index NN = tuning.Q.rows() / p, MM = tuning.S.rows() / q;
    const Index H = NN < limit ? NN : (limit < 1 ? 1 : limit);  // the longest horizon used
    const Index rows = N == Dynamic ? H : NN;                   // dynamic sizes store only those
    full_rank = NN >= MM + model.delay();
    g.resize(rows * p, q);
    k.setZero(rows * p, rows * q);
    cy.setZero(nn * p, rows * q);
    cv.setZero((mm - 1) * q, rows * q);
    model.markov(g);
    if constexpr (Full) {
      const Index stack = with_full ? rows * MM * q : 0;  // empty unless asked for (dynamic sizes allocate nothing)
      full.M_ = MM;
      full.k.setZero(rows * p, stack);
      full.cy.setZero(nn * p, stack);
      full.cv.setZero((mm - 1) * q, stack);
      full.J.setZero(stack, MM * q);
    }

    // Free-response maps of eq. (19): column c of fy is f_1..f_rows for dy_past = e_c and
    // v_past = 0; column c of fv for dy_past = 0 and v_past = e_c.
    Eigen::Matrix<Scalar, Sz::Ny, Sz::na> fy;
    Eigen::Matrix<Scalar, Sz::Ny, Sz::pv> fv;
    fy.setZero(rows * p, nn * p);
    fv.setZero(rows * p, (mm - 1) * q);
    const typename Sz::VecA no_dy = Sz::VecA::Zero(nn * p);
    const typename Sz::VecPastV no_v = Sz::VecPastV::Zero((mm - 1) * q);
    for (Index c = 0; c < nn * p; ++c) free_response(model, Sz::VecA::Unit(nn * p, c), no_v, fy.col(c));
    if constexpr (Sz::pv != 0)  // fixed m = 1: no past inputs, and fv.col() is no vector to Eigen
      for (Index c = 0; c < (mm - 1) * q; ++c)
        free_response(model, no_dy, Sz::VecPastV::Unit((mm - 1) * q, c), fv.col(c));

    for (Index h = 1; h <= H; ++h) {
      const Index Mh = h < MM ? h : MM;  // M_t = min(M, N_t)
      // G_t: h ny x M_t nu block lower-triangular Toeplitz of the Markov blocks, eq. (18).
      typename Sz::ScratchNM G = Sz::ScratchNM::Zero(h * p, Mh * q);
      for (Index i = 0; i < Mh; ++i)
        for (Index c = 0; c < q; ++c) G.col(i * q + c).tail((h - i) * p) = g.col(c).head((h - i) * p);
      // The first nu rows of K_t = (G'QG + S)^-1 G'Q (eq. 22): k_i = Q G W^-1 e_i, W symmetric.
      typename Sz::ScratchNM QG(h * p, Mh * q);
      QG.noalias() = tuning.Q.topLeftCorner(h * p, h * p) * G;
      typename Sz::ScratchMM W = tuning.S.topLeftCorner(Mh * q, Mh * q);
      W.noalias() += G.transpose() * QG;
      if (!W.allFinite()) return Status::gains_overflow;
      Eigen::LLT<typename Sz::ScratchMM> llt(W);
      if (llt.info() != Eigen::Success) return Status::gains_singular;
      for (Index c = 0; c < q; ++c) {
        const Index col = (h - 1) * q + c;
        typename Sz::ScratchM z = Sz::ScratchM::Unit(Mh * q, c);
        llt.solveInPlace(z);
        k.col(col).head(h * p).noalias() = QG * z;
        // v = k.(r - H - F), F = fy dy_past + fv v_past: fold F into the weights.
        cy.col(col).noalias() = fy.topRows(h * p).transpose() * k.col(col).head(h * p);
        cv.col(col).noalias() = fv.topRows(h * p).transpose() * k.col(col).head(h * p);
      }
      if constexpr (Full) {
        if (with_full) {
          const Index at = (h - 1) * MM * q;
          // K_t = W^-1 G'Q (every row), its rows folded with the free response, and J = L^-T.
          typename Sz::ScratchNM Kt = QG;  // K_t' = Q G W^-1
          llt.solveInPlace(Kt.transpose());
          full.k.block(0, at, h * p, Mh * q) = Kt;
          full.cy.block(0, at, nn * p, Mh * q).transpose().noalias() = Kt.transpose() * fy.topRows(h * p);
          if constexpr (Sz::pv != 0)
            full.cv.block(0, at, (mm - 1) * q, Mh * q).transpose().noalias() = Kt.transpose() * fv.topRows(h * p);
          inverse_factor(llt, full.J.block(at, 0, Mh * q, Mh * q));
        }
      }
    }
    if constexpr (Full)
      if (!full.k.allFinite() || !full.cy.allFinite() || !full.cv.allFinite() || !full.J.allFinite())
        return Status::gains_overflow;
    if (!k.allFinite() || !cy.allFinite() || !cv.allFinite()) return Status::gains_overflow;
    return Status::ok;
  }

  // The learning gain folded in (Controller: u = u(t,k-1) + gamma v, and eq. 23 is linear); the QP's
  // target is then gamma V*, the moves the unconstrained law would apply.
  void scale(Scalar gamma) {
    k *= gamma;
    cy *= gamma;
    cv *= gamma;
    if constexpr (Full) {
      full.k *= gamma;
      full.cy *= gamma;
      full.cv *= gamma;
    }
  }

  // Free response f_1..f_len of the increment model A dy = B v (eq. 11 without w) from the past
  // dy_past = [dy(t), .., dy(t-n+1)] and v_past = [v(t-1), .., v(t-m+1)], every future v zero;
  // f holds len samples of ny values.
  template <class Col>
  static void free_response(const Model& model, const typename Sz::VecA& dy_past, const typename Sz::VecPastV& v_past,
                            Col f) {
    const Index p = model.outputs(), q = model.inputs(), nn = model.order_a(), mm = model.order_b();
    for (Index j = 1; j * p <= f.size(); ++j)
      for (Index r = 0; r < p; ++r) {
        Scalar x = 0;
        for (Index i = 1; i <= nn; ++i) {  // -A_i dy(t+j-i): predicted (f) or known (dy_past)
          const Index l = j - i;
          for (Index c = 0; c < p; ++c)
            x -= model.a((i - 1) * p + r, c) * (l >= 1 ? f[(l - 1) * p + c] : dy_past[-l * p + c]);
        }
        for (Index l = j + 1; l <= mm; ++l)  // B_l v(t+j-l), past only
          for (Index c = 0; c < q; ++c) x += model.b((l - 1) * p + r, c) * v_past[(l - j - 1) * q + c];
        f[(j - 1) * p + r] = x;
      }
  }
};

}  // namespace ipilc
