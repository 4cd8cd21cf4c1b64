// Sizes, aliases and status codes shared by every ipilc header.
#pragma once

#include <Eigen/Core>
#include <type_traits>

namespace ipilc {

using Index = Eigen::Index;
constexpr int Dynamic = Eigen::Dynamic;

// m - 1 that keeps Eigen::Dynamic dynamic: the past-input window v(t-m+1..t-1) of eq. (19).
constexpr int minus_one(int m) { return m == Dynamic ? Dynamic : m - 1; }

// The sizes of one controller instantiation, with every alias it uses (conventions §2).
// n, m: orders of A and B; N, M: prediction and control horizons. Any of them may be Dynamic.
template <class Scalar_, int n_, int m_, int N_, int M_>
struct Sizes {
  using Scalar = Scalar_;
  static constexpr int n = n_, m = m_, N = N_, M = M_, mv = minus_one(m_);
  static_assert(std::is_floating_point<Scalar>::value, "Scalar must be float or double");
  static_assert(n == Dynamic || n >= 1, "n >= 1");
  static_assert(m == Dynamic || m >= 1, "m >= 1");
  static_assert(N == Dynamic || N >= 1, "N >= 1");
  static_assert(M == Dynamic || M >= 1, "M >= 1");
  static_assert(N == Dynamic || M == Dynamic || M <= N, "M <= N");

  using VecA = Eigen::Matrix<Scalar, n, 1>;      // a1..an, or dy(t), dy(t-1), .., dy(t-n+1)
  using VecB = Eigen::Matrix<Scalar, m, 1>;      // b1..bm
  using VecPastV = Eigen::Matrix<Scalar, mv, 1>; // v(t-1), .., v(t-m+1); empty when m = 1
  using VecN = Eigen::Matrix<Scalar, N, 1>;      // Markov parameters g_1..g_N
  using MatQ = Eigen::Matrix<Scalar, N, N>;
  using MatS = Eigen::Matrix<Scalar, M, M>;
  // Folded gains, one column per horizon length N_t = 1..N (column N_t - 1).
  using GainK = Eigen::Matrix<Scalar, N, N>;
  using GainY = Eigen::Matrix<Scalar, n, N>;
  using GainV = Eigen::Matrix<Scalar, mv, N>;
  // Scratch of at most N x M entries, on the stack when the sizes are fixed.
  using ScratchNM = Eigen::Matrix<Scalar, Dynamic, Dynamic, Eigen::ColMajor, N, M>;
  using ScratchMM = Eigen::Matrix<Scalar, Dynamic, Dynamic, Eigen::ColMajor, M, M>;
  using ScratchM = Eigen::Matrix<Scalar, Dynamic, 1, Eigen::ColMajor, M, 1>;
  using ScratchN = Eigen::Matrix<Scalar, Dynamic, 1, Eigen::ColMajor, N, 1>;
};

// Host-side dynamic vector and a view of caller-owned memory.
template <class Scalar>
using Vector = Eigen::Matrix<Scalar, Dynamic, 1>;
template <class Scalar>
using VectorMap = Eigen::Map<Vector<Scalar>>;

// What a check found; the core never throws, it reports.
enum class Status : int {
  ok = 0,
  bad_size,          // a runtime size disagrees with a fixed one, or is < 1
  a_not_finite,      // a has a non-finite entry
  b_not_finite,      // b has a non-finite entry
  b_all_zero,        // b is all zero: the input never reaches the output
  horizon,           // N < 1, M < 1 or M > N
  q_not_spd,         // Q is not symmetric positive definite
  s_not_spd,         // S is not symmetric positive definite
  times,             // critical times not strictly increasing inside 1..T
  lambda0,           // lambda0 outside (-2, 0], or not finite
  delay,             // N <= the input delay: g_1..g_N = 0, the horizon never sees the input
  no_gains,          // Gains::compute was not called or failed
};

inline const char* message(Status s) {
  switch (s) {
    case Status::ok: return "ok";
    case Status::bad_size: return "a size disagrees with the instantiation or is < 1";
    case Status::a_not_finite: return "a must be finite";
    case Status::b_not_finite: return "b must be finite";
    case Status::b_all_zero: return "b must not be all zero";
    case Status::horizon: return "horizons must satisfy 1 <= M <= N";
    case Status::q_not_spd: return "Q must be symmetric positive definite";
    case Status::s_not_spd: return "S must be symmetric positive definite";
    case Status::times: return "critical times must be strictly increasing inside 1..T";
    case Status::lambda0: return "lambda0 must lie in (-2, 0) (0: fixed reference)";
    case Status::delay: return "N must exceed the input delay (leading zeros of b)";
    case Status::no_gains: return "gains were not computed";
  }
  return "unknown status";
}

// Shift a short history vector by one and put x in front: h = [x, h(0), .., h(len-2)].
template <class Vec, class Scalar>
inline void push_front(Vec& h, Scalar x) {
  for (Index i = h.size() - 1; i > 0; --i) h[i] = h[i - 1];
  if (h.size() > 0) h[0] = x;
}

}  // namespace ipilc
