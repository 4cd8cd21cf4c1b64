// Sizes, aliases and status codes shared by every ipilc header.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <limits>
#include <type_traits>

namespace ipilc {

using Index = Eigen::Index;
constexpr int Dynamic = Eigen::Dynamic;

// m - 1 that keeps Eigen::Dynamic dynamic: the past-input window v(t-m+1..t-1) of eq. (19).
constexpr int minus_one(int m) { return m == Dynamic ? Dynamic : m - 1; }

// a b that keeps Eigen::Dynamic dynamic.
constexpr int times(int a, int b) { return a == Dynamic || b == Dynamic ? Dynamic : a * b; }

// The sizes of one controller instantiation, with every alias it uses (conventions §2).
// n, m: orders of A and B; N, M: prediction and control horizons; ny, nu: outputs and inputs (1, 1:
// SISO, where every alias is the scalar model's own). Any of them may be Dynamic. Signals and their
// histories are stacked time-major (docs/mimo.md): sample t of an output history holds ny values.
template <class Scalar_, int n_, int m_, int N_, int M_, int ny_ = 1, int nu_ = 1>
struct Sizes {
  using Scalar = Scalar_;
  static constexpr int n = n_, m = m_, N = N_, M = M_, ny = ny_, nu = nu_, mv = minus_one(m_);
  static constexpr int na = times(n_, ny_), nb = times(m_, nu_), pv = times(mv, nu_);  // history lengths
  static constexpr int Ny = times(N_, ny_), Mu = times(M_, nu_);                       // stacked horizons
  static_assert(std::is_floating_point<Scalar>::value, "Scalar must be float or double");
  static_assert(n == Dynamic || n >= 1, "n >= 1");
  static_assert(m == Dynamic || m >= 1, "m >= 1");
  static_assert(N == Dynamic || N >= 1, "N >= 1");
  static_assert(M == Dynamic || M >= 1, "M >= 1");
  static_assert(N == Dynamic || M == Dynamic || M <= N, "M <= N");
  static_assert(ny == Dynamic || ny >= 1, "ny >= 1");
  static_assert(nu == Dynamic || nu >= 1, "nu >= 1");

  // The model's coefficients, stacked blocks: A_1..A_n (each ny x ny) and B_1..B_m (ny x nu) one
  // under the other; SISO: the vectors a1..an and b1..bm.
  using ModelA = Eigen::Matrix<Scalar, na, ny>;
  using ModelB = Eigen::Matrix<Scalar, times(m_, ny_), nu>;
  using VecA = Eigen::Matrix<Scalar, na, 1>;      // dy(t), dy(t-1), .., dy(t-n+1), ny values each
  using VecB = Eigen::Matrix<Scalar, nb, 1>;      // u(t-1), .., u(t-m), nu values each (the plant's)
  using VecPastV = Eigen::Matrix<Scalar, pv, 1>;  // v(t-1), .., v(t-m+1); empty when m = 1
  using VecY = Eigen::Matrix<Scalar, ny, 1>;      // one sample of the outputs
  using VecU = Eigen::Matrix<Scalar, nu, 1>;      // one sample of the inputs
  using VecN = Eigen::Matrix<Scalar, Ny, nu>;     // Markov blocks g_1..g_N (ny x nu each)
  using MatQ = Eigen::Matrix<Scalar, Ny, Ny>;
  using MatS = Eigen::Matrix<Scalar, Mu, Mu>;
  // Folded gains, nu columns per horizon length N_t = 1..N (columns (N_t - 1) nu ..).
  using GainK = Eigen::Matrix<Scalar, Ny, times(N_, nu_)>;
  using GainY = Eigen::Matrix<Scalar, na, times(N_, nu_)>;
  using GainV = Eigen::Matrix<Scalar, pv, times(N_, nu_)>;
  // Scratch of at most N ny x M nu entries, on the stack when the sizes are fixed.
  using ScratchNM = Eigen::Matrix<Scalar, Dynamic, Dynamic, Eigen::ColMajor, Ny, Mu>;
  using ScratchMM = Eigen::Matrix<Scalar, Dynamic, Dynamic, Eigen::ColMajor, Mu, Mu>;
  using ScratchM = Eigen::Matrix<Scalar, Dynamic, 1, Eigen::ColMajor, Mu, 1>;
  using ScratchN = Eigen::Matrix<Scalar, Dynamic, 1, Eigen::ColMajor, Ny, 1>;
  // The constrained step's gains (Gains::full), block h-1 for N_t = h: the columns (h-1)M nu ..
  // (h-1)M nu + M_t nu - 1 of the transposed gains (each row of K_t contiguous), the rows of J.
  using StackK = Eigen::Matrix<Scalar, Ny, times(N, Mu)>;
  using StackY = Eigen::Matrix<Scalar, na, times(N, Mu)>;
  using StackV = Eigen::Matrix<Scalar, pv, times(N, Mu)>;
  using StackJ = Eigen::Matrix<Scalar, times(N, Mu), Mu>;
};

// How many outputs and inputs a task, a batch memory or a model has (SISO: one each).
struct Channels {
  Index ny = 1, nu = 1;
};

// Host-side dynamic vector and a view of caller-owned memory.
template <class Scalar>
using Vector = Eigen::Matrix<Scalar, Dynamic, 1>;
template <class Scalar>
using VectorMap = Eigen::Map<Vector<Scalar>>;

// The bounds the core accepts. Horizons: the gains store N x N values and cost about N^2 M^2 to
// compute (and are computed only up to min(N, T)); times are C ints.
constexpr Index max_N = 1000;
constexpr Index max_M = 100;
constexpr Index max_T = 2147483646;
static_assert(max_N == 1000 && max_M == 100 && max_T == 2147483646,
              "message(Status::horizon / task_length) quote them");

// The library's default tuning, defined once (Python and firmware_sim read it from here).
struct Defaults {
  static constexpr int N = 4, M = 3;
  static constexpr double Q = 5.0, S = 1.0, lambda0 = -0.8, gamma = 1.0;
  // Adaptive IPILC (adaptive.hpp): recursive least squares on the increments.
  static constexpr double forgetting = 1.0, initial_covariance = 1e4, min_information = 1e-9;
  // The divergence guard (Controller::guard): a batch whose E_p exceeds this factor times the run's
  // level (sum y_r^2, or the first E_p if larger) is diverging.
  static constexpr double divergence = 1e3;
  // The supervisor beside it (Controller::batch_status, docs/operations.md): over `window` batches,
  // a stall is inputs that stay still while E_p, above tolerance * sum y_r^2, does not fall by
  // `stall_fall`; growth is E_p rising batch after batch to more than `growth` times its best.
  static constexpr int window = 10;
  static constexpr double tolerance = 1e-6, growth = 10.0, stall_fall = 0.5;
};

// The core's numerical allowances, each a count of machine epsilons (or of iterations) with its
// reason, in one place; they are used where they are named.
struct Tolerances {
  // Q and S count as symmetric when |A - A'| <= symmetry eps (1 + max |A|): weights written by hand
  // or read from decimal text may differ in their last digits (Gains::check).
  static constexpr int symmetry = 64;
  // The sample QP (detail/qp.hpp). Its iteration bound, qp_iterations (M_t + 1): each of the
  // 2 M_t - 1 two-sided constraints may enter and leave a few times; the method needs at most M_t
  // plus its drops in practice.
  static constexpr int qp_iterations = 8;
  // A slack counts as violated only below -qp_slack eps times the magnitudes it is made of
  // (u(t+j,k-1) + V_j and its bound): a few roundings, which the final clamp removes.
  static constexpr int qp_slack = 8;
  // A step direction z with z'z <= qp_step eps^2 d'd moves nothing the rounding of d could not:
  // no primal step (t2 = inf).
  static constexpr int qp_step = 64;
  // An empty link of the feasibility chain whose ends cross by at most qp_crossing times their
  // rounding errors is rounding, not a conflict of bounds.
  static constexpr int qp_crossing = 2;
  // A measured output counts as past its limit (StepCounts::measured) only beyond output_ulps eps
  // times its magnitude and the limit's: the rounding of the plant's own arithmetic (a simulated
  // plant reaches the limit the QP put its prediction at), not a violation.
  static constexpr int output_ulps = 1024;
  // A batch's inputs are still (the supervisor's stall) when they moved from the last batch's by
  // at most `still` eps of their size, sum |u(t,k) - u(t,k-1)| <= still eps sum |u(t,k)|: rounding,
  // not learning.
  static constexpr int still = 64;
};

// What a check found; the core never throws, it reports. message() is the one text of each rule:
// the bindings raise it as a ValueError and firmware_sim prints it.
enum class Status : int {
  ok = 0,
  bad_size,          // Q not N x N, S not M x M, or a runtime size disagrees with a fixed one
  model_order,       // a or b empty (n, m >= 1)
  a_not_finite,      // a has a non-finite entry
  b_not_finite,      // b has a non-finite entry
  b_all_zero,        // b is all zero: the input never reaches the output
  horizon,           // not 1 <= M <= N, N <= max_N, M <= max_M
  q_not_spd,         // Q is not symmetric positive definite
  s_not_spd,         // S is not symmetric positive definite
  delay,             // N <= the input delay: g_1..g_N = 0, the horizon never sees the input
  gains_overflow,    // G'QG + S or the gains are not finite in this precision
  gains_singular,    // G'QG + S is numerically singular although S is positive definite
  task_length,       // T outside 1..max_T
  times,             // critical times not strictly increasing inside 1..T
  targets,           // a target is not finite, or so large that E_p could overflow
  batch_size,        // the batch memory is not sized for the task's T
  reference,         // the reference is not finite, or so large that E_p could overflow
  memory,            // the batch memory y(.,k-1), u(.,k-1) is not finite, or so large that E_p could overflow
  disturbance,       // a disturbance value is not finite, or so large that E_p could overflow
  lambda0,           // updating reference with lambda0 outside (-2, 0)
  learning_gain,     // the learning gain gamma outside (0, 1]
  noise,             // a measurement-noise value is not finite, or so large that E_p could overflow
  no_undo,           // abort_batch() without undo storage in the batch memory
  adaptation,        // RLS settings out of range (forgetting, initial covariance, min information)
  divergence,        // the divergence guard's factor is not > 1 (inf turns the guard off)
  bound_length,      // a bound of Constraints has neither 1 value nor T values
  amplitude_bounds,  // u_min > u_max somewhere, a NaN, u_min = inf or u_max = -inf
  rate_bound,        // du_max negative or NaN somewhere
  increment_bound,   // v_max negative or NaN somewhere
  actuator,          // the simulated actuator's limits are empty or NaN
  applied,           // Controller::applied: no step of this batch to report, or a non-finite input
  unbounded,         // bounds given to a Controller instantiated without room for them (NoLimiter)
  diverging,         // not a rule broken: end_batch's verdict on a batch (Controller::batch_status)
  not_ready,         // setup() was not called, or failed
  // The order of the calls (Controller::expect):
  batch_open,        // begin_batch() or a save while a batch is open
  no_batch,          // step() or end_batch() with no batch open
  batch_over,        // step() after all T steps of the batch
  batch_incomplete,  // end_batch() before all T steps of the batch
  // The supervisor (Controller::batch_status), beside diverging: end_batch's verdicts, and its settings' rule.
  rising,       // E_p rose batch after batch over the window, past Settings::growth times the best E_p so far
  stalled,      // the inputs stood still over the window while E_p stayed above the tolerance
  supervision,  // Settings: window < 0, tolerance not finite or < 0 (or tolerance sum y_r^2 not), growth not > 1
  // Multivariable (ny outputs, nu inputs):
  channels,     // the model's, the task's, the batch memory's, Q's or S's outputs and inputs disagree
  unreachable,  // a column of B all zero: that input never reaches any output
  points,       // critical points not ordered by time then output, or an output outside 0..ny-1
  // Output limits (Constraints::y_min, y_max):
  output_bounds,  // y_min > y_max somewhere, a NaN, y_min = inf or y_max = -inf
  output_room,    // output limits given to a fixed-size controller without room for them (QpLimiter)
};

// The calls whose order Controller::expect rules on: begin_batch, step, applied, end_batch, and
// `between` for what needs a quiet controller (saving its state).
enum class Call : int { begin, step, applied, end, between };

inline const char* message(Status s) {
  switch (s) {
    case Status::ok:
      return "ok";
    case Status::bad_size:
      return "sizes disagree: Q must be N x N and S M x M, and fixed sizes must match the instantiation";
    case Status::model_order:
      return "a and b must each have at least one coefficient (n, m >= 1)";
    case Status::a_not_finite:
      return "a must be finite";
    case Status::b_not_finite:
      return "b must be finite";
    case Status::b_all_zero:
      return "b must not be all zero: the input would never reach the output";
    case Status::horizon:
      return "horizons must satisfy 1 <= M <= N, N <= 1000 and M <= 100";
    case Status::q_not_spd:
      return "Q must be symmetric positive definite";
    case Status::s_not_spd:
      return "S must be symmetric positive definite";
    case Status::delay:
      return "N must exceed the model's input delay (the leading zeros of b): the prediction horizon "
             "would see no effect of the input";
    case Status::gains_overflow:
      return "the gains overflow: G'QG + S (eq. 22) is not finite in this precision; lower Q, or N on an "
             "unstable model, or rescale the model's gain";
    case Status::gains_singular:
      return "G'QG + S (eq. 22) is numerically singular: Q G'G swamps S; lower N on an unstable model, "
             "lower Q or raise S";
    case Status::task_length:
      return "T must lie in 1..2147483646";
    case Status::times:
      return "times must be strictly increasing integers inside 1..T";
    case Status::targets:
      return "values (the targets) must be finite and at most sqrt(max / (8 s)) in magnitude, so that E_p "
             "of eq. (25) cannot overflow (about 2e153 in double, 3e18 in float for s = 4)";
    case Status::batch_size:
      return "the batch memory must hold T+1 outputs, T inputs and T+1 references";
    case Status::reference:
      return "the reference must be finite and at most sqrt(max / (8 s)) in magnitude, as the targets";
    case Status::memory:
      return "the batch memory y(.,k-1), u(.,k-1) must be finite and at most sqrt(max / (8 s)) in magnitude, as the "
             "targets";
    case Status::disturbance:
      return "the disturbance must be finite and at most sqrt(max / (8 s)) in magnitude, as the targets";
    case Status::lambda0:
      return "lambda0 must lie in (-2, 0) with the updating reference (eq. 7)";
    case Status::learning_gain:
      return "the learning gain gamma must lie in (0, 1]: u(t,k) = u(t,k-1) + gamma v(t,k), gamma = 1 is the paper";
    case Status::noise:
      return "the measurement noise must be finite and at most sqrt(max / (8 s)) in magnitude, as the targets";
    case Status::adaptation:
      return "the RLS settings must have forgetting in (0, 1], initial_covariance finite and > 0, and "
             "min_information finite and >= 0";
    case Status::divergence:
      return "the divergence factor must be > 1 (E_p rising above it times max(sum y_r^2, E_p(1)) is divergence; inf: "
             "only an overflowing input is)";
    case Status::diverging:
      return "the run diverges: E_p rose above the divergence factor times the larger of sum y_r^2 and the first "
             "E_p, or an input overflowed (the fallback u(t,k-1) was used)";
    case Status::bound_length:
      return "each bound (u_min, u_max, du_max, v_max) must be a scalar (1 value) or have one value per sample (T "
             "values)";
    case Status::amplitude_bounds:
      return "u_min and u_max must not be NaN, with u_min <= u_max at every sample, u_min < inf and u_max > -inf";
    case Status::rate_bound:
      return "du_max must be >= 0 at every sample, not NaN (inf: no rate bound)";
    case Status::increment_bound:
      return "v_max must be >= 0 at every sample, not NaN (inf: no increment bound)";
    case Status::actuator:
      return "the actuator needs u_min <= u_max (u_min < inf, u_max > -inf) and du_max >= 0, none NaN";
    case Status::applied:
      return "applied() reports the input of the last step of this batch: call it after step(), with a finite input "
             "at most sqrt(max / (8 s)) in magnitude, as a measurement";
    case Status::unbounded:
      return "bounds need a controller instantiated with room for them: Controller<Scalar, n, m, N, M, "
             "ipilc::QpLimiter>";
    case Status::no_undo:
      return "abort_batch() needs undo storage (Batch::undo_size(): 3T+2 values for one output and input) in the batch "
             "memory: Batch(y, u, r, T, undo)";
    case Status::not_ready:
      return "the controller is not set up: setup() was not called or failed";
    case Status::batch_open:
      return "called during a batch: end it with end_batch(y(T)), or undo it with abort_batch(), first";
    case Status::no_batch:
      return "no batch is open: call begin_batch() first";
    case Status::batch_over:
      return "all T steps of the batch are taken: end it with end_batch(y(T))";
    case Status::batch_incomplete:
      return "the batch needs all T steps (t = 0..T-1) first";
    case Status::rising:
      return "the run diverges: E_p rose in every batch of the supervisor's window, to more than its growth factor "
             "times the best E_p so far";
    case Status::stalled:
      return "the learning has stalled: the inputs stood still over the supervisor's window while E_p stayed above "
             "its tolerance times sum y_r^2 (bounds the targets cannot be reached within, or a model too far from "
             "the plant)";
    case Status::channels:
      return "the channels disagree: a is (n ny) x ny and b (m ny) x nu (stacked blocks), the task and the batch "
             "memory have the model's ny outputs (and the memory its nu inputs), Q is (N ny) square and S (M nu) "
             "square";
    case Status::unreachable:
      return "an input never reaches any output: every column of B (every input) needs a nonzero coefficient";
    case Status::points:
      return "the critical points must be ordered by time, then by output, each (time, output) once, every output "
             "inside 0..ny-1";
    case Status::output_room:
      return "output limits at fixed sizes need a controller with room for them: Controller<Scalar, n, m, N, M, "
             "ipilc::QpOutputLimiter>";
    case Status::output_bounds:
      return "y_min and y_max must not be NaN, with y_min <= y_max at every sample and output, y_min < inf and "
             "y_max > -inf";
    case Status::supervision:
      return "the supervisor needs window >= 0 (0: off), a finite tolerance >= 0 (with tolerance * sum y_r^2 finite) "
             "and a growth factor > 1";
  }
  return "unknown status";
}

// The largest magnitude of a target, reference, output or disturbance: with every |y_r|, |y| at most
// L = sqrt(max / (8 s)), E_p = sum_i (y_r(t_i) - y(t_i))^2 over s points is at most 4 s L^2 = max / 2,
// finite with room for the rounding of the sum. A measured |y| above it is a fault (Controller).
template <class Scalar>
Scalar signal_limit(Index s) {
  return std::sqrt(std::numeric_limits<Scalar>::max() / (Scalar(8) * Scalar(s < 1 ? 1 : s)));
}

// Every x[0..count) at most `limit` in magnitude (so finite).
template <class Scalar>
bool bounded(const Scalar* x, Index count, Scalar limit) {
  for (Index i = 0; i < count; ++i)
    if (!(std::abs(x[i]) <= limit)) return false;  // also false for NaN
  return true;
}

// Every x[0..count) finite and within signal_limit(s).
template <class Scalar>
bool in_range(const Scalar* x, Index count, Index s) {
  return bounded(x, count, signal_limit<Scalar>(s));
}

// The rule of a signal (targets, reference, memory, disturbance): ok, or `what` when out of range.
template <class Scalar>
Status check_range(Status what, const Scalar* x, Index count, Index s) {
  return in_range(x, count, s) ? Status::ok : what;
}

// Shift a short history vector by one and put x in front: h = [x, h(0), .., h(len-2)].
template <class Vec, class Scalar>
inline void push_front(Vec& h, Scalar x) {
  for (Index i = h.size() - 1; i > 0; --i) h[i] = h[i - 1];
  if (h.size() > 0) h[0] = x;
}

// Moves a history of samples of `width` values each back by one sample: h[0..width) is then free
// for the newest (the oldest is dropped).
template <class Vec>
inline void shift(Vec& h, Index width) {
  for (Index i = h.size() - 1; i >= width; --i) h[i] = h[i - width];
}

// The same as push_front for such a history (one sample: x[0..width)). Width 1 is push_front.
template <class Vec, class X>
inline void push_front(Vec& h, const X& x, Index width) {
  shift(h, width);
  for (Index i = 0; i < width && i < h.size(); ++i) h[i] = x[i];
}

// Room for one sample of a vector whose size is known only at setup (Vec dynamic: held here,
// sized by resize() at setup, so that the step allocates nothing); for a fixed size nothing is
// held, and room(own) is the caller's own, on its stack.
template <class Vec, bool = Vec::RowsAtCompileTime == Dynamic>
struct SampleRoom {
  void resize(Index) {}
  Vec& operator()(Vec& own) { return own; }
};
template <class Vec>
struct SampleRoom<Vec, true> {
  Vec room;
  void resize(Index size) { room.setZero(size); }
  Vec& operator()(Vec&) { return room; }
};

}  // namespace ipilc
