// ipilc_bench: nanoseconds per controller step on a paper case, by a small harness of its own
// (std::chrono::steady_clock, repetitions, medians). Prints one JSON object on stdout.
//
// What is timed. A closed-loop run (controller + CARIMA plant, 30 iterations) is made once and its
// outputs y(t,k) are recorded. The controller is then replayed on the recorded outputs: the
// controller is deterministic, so the replay computes exactly the closed-loop inputs (checked
// bit for bit), with the plant simulation taken out of the timed loop. step_ns is the median over
// repetitions of (time of R replays of all iterations) / (R * iterations * T). The plant alone
// and the closed loop are timed the same way and reported beside it.
//
// The straightforward form is a plain per-sample implementation of eqs. (19)-(23), with the
// matrices A0, A1, B0, B1, G, F and K formed by matrix products every sample (Eigen::Dynamic).
// It is the benchmark's reference, not library code.
//
// The constrained step (Controller<double,2,2,4,3,QpLimiter>, "constrained" in the JSON), replayed
// the same way: with bounds given but never active (+-1e9 on u and du), against the unconstrained
// step, interleaved (ratio: median of the per-repetition ratios); and with bounds that bind
// (bench_constrained: 60% of the converged run's peak |u|, and a rate bound), its own closed loop.
// Per-step times of the binding run: the steady clock read around every step of many replays, less
// the median cost of two back-to-back reads; reported pooled (median, p99, p99.9, max: the max is
// the machine's, preemption included) and per sample (k, t) as the median over replays, whose
// largest is the step's structural worst case. Each sample's QP is recomputed beside the controller
// from the gains and the batch memory (checked bit for bit against its inputs), which gives the
// samples where the QP ran, its iterations, and the QPs of one batch, timed alone (SampleQp::solve,
// each with the warm start it had in the controller).
//
// The sample QP against DAQP's C library ("qp_vs_daqp"; compare_with_daqp, wood_berry_daqp in
// bench_mimo.hpp, DAQP's side in bench_daqp.cpp): every QP of the binding run that ran, solved by
// the core and by DAQP from C++, the solutions compared and the passes timed interleaved; and the
// same on Wood-Berry's sample QPs of two inputs (time_against_daqp). Built only when CMake
// obtained DAQP's sources (cpp/bench/CMakeLists.txt); else the object says why not.
//
// Usage: ipilc_bench [--quick] [--reps R] [--step-reps S] [--case stable|unstable] [--iterations K]
#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <string>
#include <type_traits>
#include <vector>

#include "ipilc.hpp"
#include "ipilc/detail/paper_cases.hpp"
#ifdef IPILC_BENCH_DAQP_VERSION
#include "bench_daqp.hpp"
#endif

using ipilc::Index;
using Clock = std::chrono::steady_clock;

namespace {

volatile double sink;  // keeps results observable so that no timed loop is optimized away

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

double median(std::vector<double> x) {
  std::sort(x.begin(), x.end());
  const size_t h = x.size() / 2;
  return x.size() % 2 ? x[h] : 0.5 * (x[h - 1] + x[h]);
}

struct Timing {
  double median_ns, min_ns, max_ns;
  int reps;
  long long samples_per_rep;
};

// Times fn() (which processes `samples` samples) `reps` times, after calibrating an inner count so
// that one repetition lasts at least `min_seconds`. Returns ns per sample.
template <class Fn>
Timing time_per_sample(Fn fn, long long samples, int reps, double min_seconds) {
  fn();  // warm up caches and branch predictors
  long long inner = 1;
  for (;;) {
    const auto t0 = Clock::now();
    for (long long i = 0; i < inner; ++i) fn();
    if (seconds_since(t0) >= min_seconds || inner >= (1LL << 30)) break;
    inner *= 2;
  }
  std::vector<double> ns(reps);
  for (int r = 0; r < reps; ++r) {
    const auto t0 = Clock::now();
    for (long long i = 0; i < inner; ++i) fn();
    ns[r] = seconds_since(t0) * 1e9 / double(inner * samples);
  }
  return {median(ns), *std::min_element(ns.begin(), ns.end()), *std::max_element(ns.begin(), ns.end()), reps,
          inner * samples};
}

// One closed-loop run recorded: y(t,k) row-major (K x (T+1)), u(t,k) (K x T), E_p(k).
struct Recording {
  Index T = 0, K = 0;
  std::vector<double> y, u, ep;
};

// The library's controller on one paper case, for one instantiation (Limiter: QpLimiter for the
// actuator limits `limits`, which setup() passes when set).
template <class Scalar, int n, int m, int N, int M,
          template <class, int, int, int, int, int, int> class Limiter = ipilc::NoLimiter>
struct Library {
  using ScalarT = Scalar;
  static constexpr int nn = n, mm = m;
  using Ctl = ipilc::Controller<Scalar, n, m, N, M, Limiter>;
  const ipilc::PaperCase& pc;
  const ipilc::Constraints<Scalar>* limits = nullptr;
  ipilc::Carima<Scalar, n, m> model;
  Scalar values[4];
  ipilc::Task<Scalar> task;
  std::vector<Scalar> y, u, r, r0;
  Index T;

  explicit Library(const ipilc::PaperCase& pc_)
      : pc(pc_), model(ipilc::model_of<Scalar, n, m>(pc_)), task(ipilc::task_of(pc_, values)), T(pc_.T) {
    y.assign(T + 1, 0);
    u.assign(T, 0);
    r0.assign(T + 1, 0);
    ipilc::VectorMap<Scalar> r0m(r0.data(), T + 1);
    ipilc::initial_reference(ipilc::InitialReference::smooth, task, r0m);
    r = r0;
  }
  Library(const Library&) = delete;  // task views values

  // The controller on this memory (gains computed here, outside any timed loop).
  void setup(Ctl& ctl) {
    const ipilc::Batch<Scalar> batch(y.data(), u.data(), r.data(), T);
    if (ctl.setup(model, ipilc::tuning_of<Scalar, N, M>(pc), task, batch,
                  {ipilc::ReferenceMode::updating, Scalar(pc.lambda0)}, limits) != ipilc::Status::ok)
      std::abort();
  }

  // Iteration 0 and the initial reference r(.,1).
  void restart() {
    std::fill(y.begin(), y.end(), Scalar(0));
    std::fill(u.begin(), u.end(), Scalar(0));
    std::copy(r0.begin(), r0.end(), r.begin());
  }
};

// Closed loop with the plant: records y, u, E_p for every iteration.
template <class Lib>
Recording record(Lib& lib, Index K) {
  using Scalar = typename Lib::ScalarT;
  lib.restart();
  typename Lib::Ctl ctl;
  lib.setup(ctl);
  ipilc::CarimaPlant<Scalar, Lib::nn, Lib::mm> plant(lib.model);
  Recording rec;
  rec.T = lib.T;
  rec.K = K;
  for (Index k = 0; k < K; ++k) {
    ctl.begin_batch();
    plant.reset();
    for (Index t = 0; t < lib.T; ++t) {
      const Scalar y = plant.output(0);
      rec.y.push_back(y);
      const Scalar u = ctl.step(y);
      rec.u.push_back(u);
      plant.input(u);
    }
    const Scalar y = plant.output(0);
    rec.y.push_back(y);
    rec.ep.push_back(ctl.end_batch(y));
  }
  return rec;
}

// The straightforward per-sample IPILC of eqs. (19)-(23): every matrix formed and multiplied
// every sample, Eigen::Dynamic, heap allowed. Same reference update and error as the library.
struct Straightforward {
  using Mat = Eigen::MatrixXd;
  using Vec = Eigen::VectorXd;
  Vec a, b;
  Mat Q, S;
  Index N, M, T;
  std::vector<int> times;
  double lambda0;
  std::vector<double> y, u, r;  // batch memory: y(.,k-1), u(.,k-1), r(.,k)
  std::vector<double> dy, v;    // dy(0..t), v(0..t-1) of this batch
  Index t = 0, next = 0;
  double ep = 0;

  Straightforward(const ipilc::PaperCase& pc, const std::vector<double>& r0)
      : a(2), b(2), N(pc.N), M(pc.M), T(pc.T), times(pc.times, pc.times + 4), lambda0(pc.lambda0) {
    a << pc.a[0], pc.a[1];
    b << pc.b[0], pc.b[1];
    Q = pc.Q * Mat::Identity(N, N);
    S = pc.S * Mat::Identity(M, M);
    y.assign(T + 1, 0.0);
    u.assign(T, 0.0);
    r = r0;
  }

  void begin_batch() {
    t = 0;
    next = 0;
    ep = 0;
    dy.clear();
    v.clear();
  }

  void measure(Index tau, double yt) {
    dy.push_back(yt - y[tau]);
    y[tau] = yt;
    if (next < Index(times.size()) && times[next] == tau) {
      ++next;
      ep += (r[tau] - yt) * (r[tau] - yt);
    } else if (tau >= 1) {
      r[tau] += lambda0 * (r[tau] - yt);  // eq. (7)
    }
  }

  double step(double yt) {
    measure(t, yt);
    const Index n = a.size(), m = b.size();
    const Index h = std::min(N, T - t), Mh = std::min(M, h);  // N_t, M_t
    // Eqs. (14)-(15): A1 dy(t+1..t+h) + A0 dy(t-n+1..t) = B1 v(t..t+h-1) + B0 v(t-m+1..t-1).
    Mat A0 = Mat::Zero(h, n), A1 = Mat::Zero(h, h), B0 = Mat::Zero(h, m - 1), B1 = Mat::Zero(h, h);
    for (Index j = 0; j < h; ++j) {
      for (Index i = 0; i <= n; ++i) {  // alpha_i dy(t+1+j-i), alpha_0 = 1
        const double alpha = i == 0 ? 1.0 : a[i - 1];
        const Index c = j - i;  // dy(t+1+c): future when c >= 0, else dy_past column n + c
        if (c >= 0)
          A1(j, c) = alpha;
        else if (n + c >= 0)
          A0(j, n + c) = alpha;
      }
      for (Index l = 1; l <= m; ++l) {  // b_l v(t+1+j-l)
        const Index c = j + 1 - l;      // v(t+c): future when c >= 0, else v_past column m - 1 + c
        if (c >= 0)
          B1(j, c) = b[l - 1];
        else if (m - 1 + c >= 0)
          B0(j, m - 1 + c) = b[l - 1];
      }
    }
    Vec dyp = Vec::Zero(n), vp = Vec::Zero(m - 1);  // dy(t-n+1..t), v(t-m+1..t-1), zero before t = 0
    for (Index c = 0; c < n; ++c) {
      const Index tau = t - n + 1 + c;
      if (tau >= 0) dyp[c] = dy[tau];
    }
    for (Index c = 0; c + 1 < m; ++c) {
      const Index tau = t - m + 1 + c;
      if (tau >= 0) vp[c] = v[tau];
    }
    const Mat A1inv = A1.triangularView<Eigen::Lower>().solve(Mat::Identity(h, h));
    const Mat G = (A1inv * B1).leftCols(Mh);                   // eq. (18)
    const Vec F = A1inv * (B0 * vp) - A1inv * (A0 * dyp);      // eq. (19)
    const Vec H = Eigen::Map<const Vec>(y.data() + t + 1, h);  // eq. (20)
    const Vec rr = Eigen::Map<const Vec>(r.data() + t + 1, h);
    const Mat Qt = Q.topLeftCorner(h, h), St = S.topLeftCorner(Mh, Mh);
    const Mat GtQ = G.transpose() * Qt;
    const Mat K = (GtQ * G + St).llt().solve(GtQ);  // eq. (22)
    const double vt = K.row(0).dot(rr - F - H);     // eq. (23)
    v.push_back(vt);
    u[t] += vt;  // eq. (9)
    return u[t++];
  }

  double end_batch(double yt) {
    measure(T, yt);
    return ep;
  }

  void restart(const std::vector<double>& r0) {
    std::fill(y.begin(), y.end(), 0.0);
    std::fill(u.begin(), u.end(), 0.0);
    r = r0;
  }
};

// Replays the recorded outputs through a controller (all iterations); returns max |u - u_rec|.
template <class Ctl, class Scalar>
double replay(Ctl& ctl, const std::vector<Scalar>& ys, const Recording& rec, bool compare) {
  const Index T = rec.T;
  double diff = 0, acc = 0;
  for (Index k = 0; k < rec.K; ++k) {
    const Scalar* yk = ys.data() + k * (T + 1);
    ctl.begin_batch();
    for (Index t = 0; t < T; ++t) {
      const double u = ctl.step(yk[t]);
      if (compare) diff = std::max(diff, std::fabs(u - rec.u[k * T + t]));
      acc += u;
    }
    acc += ctl.end_batch(yk[T]);
  }
  sink = acc;
  return diff;
}

struct StepResult {
  Timing step, plant, loop;
  double replay_diff, ep_last;
};

template <class Scalar, int n, int m, int N, int M>
StepResult bench_library(const ipilc::PaperCase& pc, Index K, int reps, double min_s) {
  Library<Scalar, n, m, N, M> lib(pc);
  const Recording rec = record(lib, K);
  const std::vector<Scalar> ys(rec.y.begin(), rec.y.end());
  const long long samples = (long long)(K * pc.T);
  StepResult out{};
  out.ep_last = rec.ep.back();

  // The controller alone, replayed on the recorded outputs.
  lib.restart();
  typename Library<Scalar, n, m, N, M>::Ctl ctl;
  lib.setup(ctl);
  out.replay_diff = replay(ctl, ys, rec, true);
  out.step = time_per_sample(
      [&] {
        lib.restart();
        replay(ctl, ys, rec, false);
      },
      samples, reps, min_s);

  // The plant alone, driven by the recorded inputs.
  const std::vector<Scalar> us(rec.u.begin(), rec.u.end());
  ipilc::CarimaPlant<Scalar, n, m> plant(lib.model);
  out.plant = time_per_sample(
      [&] {
        Scalar acc = 0;
        for (Index k = 0; k < K; ++k) {
          plant.reset();
          for (Index t = 0; t < pc.T; ++t) {
            acc += plant.output(0);
            plant.input(us[k * pc.T + t]);
          }
          acc += plant.output(0);
        }
        sink = acc;
      },
      samples, reps, min_s);

  // The closed loop, controller and plant together (as ipilc::run, without the recording).
  out.loop = time_per_sample(
      [&] {
        lib.restart();
        Scalar acc = 0;
        for (Index k = 0; k < K; ++k) {
          ctl.begin_batch();
          plant.reset();
          for (Index t = 0; t < pc.T; ++t) plant.input(ctl.step(plant.output(0)));
          acc += ctl.end_batch(plant.output(0));
        }
        sink = acc;
      },
      samples, reps, min_s);
  return out;
}

void print_timing(const char* key, const Timing& t, bool last = false) {
  std::printf(
      "    \"%s\": {\"median\": %.4g, \"min\": %.4g, \"max\": %.4g, \"reps\": %d, \"samples_per_rep\": %lld}%s\n", key,
      t.median_ns, t.min_ns, t.max_ns, t.reps, t.samples_per_rep, last ? "" : ",");
}

// ---- The constrained step (conventions §10) ------------------------------------------------------

// A compiler barrier: memory written before it is written, and read after it is read again.
inline void clobber() {
#if defined(__GNUC__) || defined(__clang__)
  asm volatile("" ::: "memory");
#endif
}

// Several functions over the same samples, timed interleaved: repetition r runs each once (inner
// times), in an order rotated by r, so that a slow phase of the shared machine hits them alike.
// ratio[i]: the median over repetitions of (time of fn i) / (time of fn 0) within a repetition.
struct Interleaved {
  std::vector<Timing> t;
  std::vector<double> ratio;
};

Interleaved time_interleaved(const std::vector<std::function<void()>>& fns, long long samples, int reps,
                             double min_seconds) {
  const size_t F = fns.size();
  for (const auto& f : fns) f();
  long long inner = 1;
  for (;;) {  // calibrated on the slowest
    double slowest = 0;
    for (const auto& f : fns) {
      const auto t0 = Clock::now();
      for (long long i = 0; i < inner; ++i) f();
      slowest = std::max(slowest, seconds_since(t0));
    }
    if (slowest >= min_seconds || inner >= (1LL << 30)) break;
    inner *= 2;
  }
  std::vector<std::vector<double>> ns(F, std::vector<double>(reps));
  for (int r = 0; r < reps; ++r)
    for (size_t j = 0; j < F; ++j) {
      const size_t i = (j + size_t(r)) % F;
      const auto t0 = Clock::now();
      for (long long q = 0; q < inner; ++q) fns[i]();
      ns[i][r] = seconds_since(t0) * 1e9 / double(inner * samples);
    }
  Interleaved out;
  for (size_t i = 0; i < F; ++i) {
    out.t.push_back({median(ns[i]), *std::min_element(ns[i].begin(), ns[i].end()),
                     *std::max_element(ns[i].begin(), ns[i].end()), reps, inner * samples});
    std::vector<double> q(reps);
    for (int r = 0; r < reps; ++r) q[r] = ns[i][r] / ns[0][r];
    out.ratio.push_back(median(q));
  }
  return out;
}

double quantile(std::vector<double> x, double p) {  // nearest rank
  std::sort(x.begin(), x.end());
  const size_t i = size_t(std::ceil(p * double(x.size())));
  return x[std::min(x.size() - 1, i == 0 ? 0 : i - 1)];
}

struct Summary {
  double mean = 0, min = 0, max = 0, last = 0;
};
Summary summarize(const std::vector<double>& x) {
  Summary s;
  if (x.empty()) return s;
  for (double v : x) s.mean += v;
  s.mean /= double(x.size());
  s.min = *std::min_element(x.begin(), x.end());
  s.max = *std::max_element(x.begin(), x.end());
  s.last = x.back();
  return s;
}

// ---- The sample QP against DAQP ("qp_vs_daqp") --------------------------------------------------

// W = G_t'Q_tG_t + S_t of eq. (22) for horizon h and M_t = Mh moves, formed here from the model's
// Markov blocks (ny x nu each), apart from the core's factor J = L^-T: DAQP's H.
template <class Model, class QMat, class SMat>
Eigen::MatrixXd horizon_metric(const Model& model, const QMat& Q, const SMat& S, Index h, Index Mh) {
  const Index p = model.outputs(), q = model.inputs();
  Eigen::MatrixXd g(h * p, q);
  model.markov(g);
  Eigen::MatrixXd G = Eigen::MatrixXd::Zero(h * p, Mh * q);
  for (Index i = 0; i < Mh; ++i) G.block(i * p, i * q, (h - i) * p, q) = g.topRows((h - i) * p);
  const Eigen::MatrixXd Qh = Q.topLeftCorner(h * p, h * p), Sh = S.topLeftCorner(Mh * q, Mh * q);
  return G.transpose() * Qh * G + Sh;
}

// The comparison's figures (one case). core_*: SampleQp::solve as the controller calls it, with
// the warm start (Hint) the controller had, and without one; daqp_ns: DAQP set up once per
// horizon length, then per QP only f and the bounds updated (its working set carried over from
// the previous QP); quadprog_ns: daqp_quadprog, setup and solve per QP. Both with primal_tol =
// daqp_primal_tol, at which DAQP's solutions agree with the core's to rounding; daqp_default_ns:
// the warm solve at DAQP's default settings (primal_tol 1e-6: x within about that of the exact
// solution). ns per QP, each the median over repetitions of a pass over every QP in order, the
// passes interleaved.
struct QpVsDaqp {
  std::string error;  // empty: measured
  // relaxed: QPs the core relaxed or did not finish, whose dense QP below is not the one it solved
  int count = 0, relaxed = 0, batches = 0, not_optimal = 0, not_optimal_quadprog = 0;
  long long box_active = 0, rate_active = 0;
  int active_max = 0, daqp_iter_max = 0;
  double core_ns = 0, core_cold_ns = 0, daqp_ns = 0, quadprog_ns = 0, ratio = 0, ratio_quadprog = 0;
  double max_dx = 0, max_dx_quadprog = 0, max_dx_cold = 0, daqp_iter_mean = 0, core_iter_mean = 0;
  double daqp_default_ns = 0, ratio_default = 0, max_dx_default = 0;  // DAQP at its default primal_tol
  int not_optimal_default = 0;
  double kkt = 0;  // Wood-Berry: the largest violation of the box QP's optimality conditions by DAQP's x
  double u_ss[2] = {0, 0}, u_lo[2] = {0, 0}, u_hi[2] = {0, 0};  // Wood-Berry: the steady inputs, the box
};

#ifdef IPILC_BENCH_DAQP_VERSION
constexpr double daqp_primal_tol = 1e-12;

// Active rows of a solution: box rows (simple bounds) and the other rows, within tol.
void count_active(const daqp_bench::Shape& s, const daqp_bench::Problem& p, const std::vector<double>& x, double tol,
                  QpVsDaqp& out) {
  int a = 0;
  for (int i = 0; i < s.n; ++i) {
    const bool on = x[size_t(i)] <= p.lower[size_t(i)] + tol || x[size_t(i)] >= p.upper[size_t(i)] - tol;
    out.box_active += on;
    a += on;
  }
  for (int r = 0; r < s.rows; ++r) {
    double ax = 0;
    for (int i = 0; i < s.n; ++i) ax += s.A[size_t(r * s.n + i)] * x[size_t(i)];
    const size_t b = size_t(s.n + r);
    const bool on = ax <= p.lower[b] + tol || ax >= p.upper[b] - tol;
    out.rate_active += on;
    a += on;
  }
  out.active_max = std::max(out.active_max, a);
}

// The figures of QpVsDaqp that compare_with_daqp and wood_berry_daqp share, on the dense QPs
// `dense` of `shapes`. core(i) solves QP i by the core as the case times it and returns its
// QpOutcome, leaving the solution in x[0..n); cold(i) (nullptr where the case has none) solves it
// again without the warm start: core_cold_ns, max_dx_cold. DAQP solves every QP at primal_tol =
// daqp_primal_tol, warm and by daqp_quadprog, and warm at its default settings. After one solve of
// each: max_dx (the core's x against DAQP's warm one), the rows of DAQP's warm x within active_tol
// of a bound (count_active), and check(i, x_core, x_warm, x_quadprog, x_default), the case's own
// comparisons of QP i. Then timed: a pass over every QP in order per solver, the passes
// interleaved (time_interleaved), each ratio against the core's pass.
template <class Core, class Cold, class Check>
void time_against_daqp(const std::vector<daqp_bench::Shape>& shapes, const std::vector<daqp_bench::Problem>& dense,
                       const double* x, const Core& core, const Cold& cold, const Check& check, double active_tol,
                       int reps, double min_s, QpVsDaqp& out) {
  constexpr bool has_cold = !std::is_same_v<Cold, std::nullptr_t>;
  const size_t count = dense.size();
  std::vector<Eigen::VectorXd> core_x(count);
  long long core_iters = 0;
  for (size_t i = 0; i < count; ++i) {
    const int n = shapes[size_t(dense[i].shape)].n;
    const ipilc::QpOutcome o = core(i);
    if (o.kept != ipilc::Kept::all || !o.solved) ++out.relaxed;  // not the dense QP dense[i]
    core_iters += o.iterations;
    core_x[i] = Eigen::Map<const Eigen::VectorXd>(x, n);
    if constexpr (has_cold) {
      cold(i);
      for (int j = 0; j < n; ++j) out.max_dx_cold = std::max(out.max_dx_cold, std::fabs(core_x[i][j] - x[j]));
    }
  }
  out.core_iter_mean = double(core_iters) / double(count);

  daqp_bench::Solver daqp(shapes, dense, daqp_primal_tol), dflt(shapes, dense);
  daqp.solve_warm();
  daqp.solve_quadprog();
  dflt.solve_warm();
  out.not_optimal = daqp.not_optimal_warm();
  out.not_optimal_quadprog = daqp.not_optimal_quadprog();
  out.not_optimal_default = dflt.not_optimal_warm();
  out.daqp_iter_mean = daqp.iterations_mean();
  out.daqp_iter_max = daqp.iterations_max();
  for (size_t i = 0; i < count; ++i) {
    const daqp_bench::Shape& s = shapes[size_t(dense[i].shape)];
    const std::vector<double>& xw = daqp.x_warm(i);
    for (int j = 0; j < s.n; ++j) out.max_dx = std::max(out.max_dx, std::fabs(core_x[i][j] - xw[size_t(j)]));
    check(i, core_x[i], xw, daqp.x_quadprog(i), dflt.x_warm(i));
    count_active(s, dense[i], xw, active_tol, out);
  }

  // The core's pass first (the ratios' base), the one without a warm start before DAQP's default.
  std::vector<std::function<void()>> passes{[&] {
                                              for (size_t i = 0; i < count; ++i) core(i);
                                              sink = x[0];
                                            },
                                            [&] {
                                              daqp.solve_warm();
                                              sink = daqp.x_warm(0)[0];
                                            },
                                            [&] {
                                              daqp.solve_quadprog();
                                              sink = daqp.x_quadprog(0)[0];
                                            }};
  if constexpr (has_cold)
    passes.push_back([&] {
      for (size_t i = 0; i < count; ++i) cold(i);
      sink = x[0];
    });
  passes.push_back([&] {
    dflt.solve_warm();
    sink = dflt.x_warm(0)[0];
  });
  const Interleaved t = time_interleaved(passes, (long long)count, reps, min_s);
  const size_t last = passes.size() - 1;  // DAQP at its default settings
  out.core_ns = t.t[0].median_ns;
  out.daqp_ns = t.t[1].median_ns;
  out.quadprog_ns = t.t[2].median_ns;
  if constexpr (has_cold) out.core_cold_ns = t.t[3].median_ns;
  out.daqp_default_ns = t.t[last].median_ns;
  out.ratio = t.ratio[1];
  out.ratio_quadprog = t.ratio[2];
  out.ratio_default = t.ratio[last];
}
#endif

// One sample's QP as the constrained step forms it (QpLimiter::bound), kept to be timed alone.
template <int M>
struct SampleProblem {
  Index k, t, Mt;
  double up[M], xstar[M];
  double u_last;
  bool ran;  // V* broke a bound: the dual active set ran (else solve() returned V* as it came)
  typename ipilc::SampleQp<double, M>::Hint hint;  // the warm start it was given
};

// The sample QPs whose V* breaks a bound, so that the QP runs (every batch of the binding run),
// solved by the core and by DAQP on the same problems. For DAQP each is written as the dense QP
// of conventions §10 in the moves V: H = W = G_t'Q_tG_t + S_t (horizon_metric), f = -W V*; simple
// bounds u_min - u(t+j,k-1) <= V_j <= u_max - u(t+j,k-1), at j = 0 also the rate bound against
// u(t-1,k); rows V_j - V_{j-1} within -+du_max - (u(t+j,k-1) - u(t+j-1,k-1)). The core's V is its
// QP's solution (before the clamp that follows it in QpLimiter::bound).
template <int M, class Model, class GainsT, class TuningT>
QpVsDaqp compare_with_daqp(const std::vector<SampleProblem<M>>& problems, const Model& model, const TuningT& tuning,
                           const GainsT& gains, const ipilc::Constraints<double>& c, Index N, Index T, int reps,
                           double min_s) {
  QpVsDaqp out;
#ifndef IPILC_BENCH_DAQP_VERSION
  (void)problems, (void)model, (void)tuning, (void)gains, (void)c, (void)N, (void)T, (void)reps, (void)min_s;
  out.error = IPILC_BENCH_DAQP_ERROR;
#else
  const ipilc::Limits<double> lim(c);  // scalars: sample 0's are every sample's
  const double u_min = lim.u_min(0), u_max = lim.u_max(0), du = lim.du_max(0);
  std::vector<daqp_bench::Shape> shapes(static_cast<size_t>(N));
  for (Index h = 1; h <= N; ++h) {
    const Index Mh = std::min<Index>(h, M);
    daqp_bench::Shape& s = shapes[size_t(h - 1)];
    s.n = int(Mh);
    s.rows = int(Mh - 1);
    const Eigen::MatrixXd W = horizon_metric(model, tuning.Q, tuning.S, h, Mh);
    s.H.assign(W.data(), W.data() + W.size());
    s.A.assign(size_t(s.rows * s.n), 0.0);
    for (int r = 0; r < s.rows; ++r) {
      s.A[size_t(r * s.n + r)] = -1.0;
      s.A[size_t(r * s.n + r + 1)] = 1.0;
    }
  }
  std::vector<const SampleProblem<M>*> set;
  std::vector<daqp_bench::Problem> dense;
  std::vector<Index> batches;  // those with such a QP
  for (const auto& p : problems) {
    if (!p.ran) continue;
    const Index h = std::min<Index>(N, T - p.t);
    const daqp_bench::Shape& s = shapes[size_t(h - 1)];
    daqp_bench::Problem d;
    d.shape = int(h - 1);
    Eigen::Map<const Eigen::MatrixXd> W(s.H.data(), s.n, s.n);
    Eigen::Map<const Eigen::VectorXd> xs(p.xstar, s.n);
    const Eigen::VectorXd f = -(W * xs);
    d.f.assign(f.data(), f.data() + f.size());
    d.lower.resize(size_t(s.n + s.rows));
    d.upper.resize(size_t(s.n + s.rows));
    for (int j = 0; j < s.n; ++j) {
      d.lower[size_t(j)] = u_min - p.up[j];
      d.upper[size_t(j)] = u_max - p.up[j];
    }
    d.lower[0] = std::max(d.lower[0], p.u_last - du - p.up[0]);
    d.upper[0] = std::min(d.upper[0], p.u_last + du - p.up[0]);
    for (int r = 0; r < s.rows; ++r) {
      const double step = p.up[r + 1] - p.up[r];
      d.lower[size_t(s.n + r)] = -du - step;
      d.upper[size_t(s.n + r)] = du - step;
    }
    set.push_back(&p);
    dense.push_back(std::move(d));
    if (batches.empty() || batches.back() != p.k) batches.push_back(p.k);
  }
  out.count = int(set.size());
  out.batches = int(batches.size());
  if (set.empty()) {
    out.error = "no sample QP with a binding bound";
    return out;
  }

  // The core, as bench_constrained times it: from V*, the factor J of the gains, the hint it had.
  ipilc::SampleQp<double, M> qp;
  qp.reserve(M);
  typename ipilc::SampleQp<double, M>::Hint hint;
  hint.reserve(M);
  Eigen::Matrix<double, M, 1> x;
  const auto core = [&](size_t i, bool with_hint) {
    const SampleProblem<M>& p = *set[i];
    const Index h = std::min<Index>(N, T - p.t), at = (h - 1) * M;
    for (Index j = 0; j < p.Mt; ++j) x[j] = p.xstar[j];
    clobber();
    if (!with_hint) return qp.solve(lim, p.t, p.Mt, p.up, p.u_last, gains.full.J.block(at, 0, p.Mt, p.Mt), x);
    hint.t = p.hint.t;
    for (Index j = 0; j < p.Mt; ++j) {
      hint.box[j] = p.hint.box[j];
      hint.rate[j] = p.hint.rate[j];
    }
    return qp.solve(lim, p.t, p.Mt, p.up, p.u_last, gains.full.J.block(at, 0, p.Mt, p.Mt), x, hint);
  };
  // DAQP's x against the core's, at either tolerance.
  const auto check = [&](size_t, const Eigen::VectorXd& xc, const std::vector<double>&, const std::vector<double>& xq,
                         const std::vector<double>& xd) {
    for (Index j = 0; j < xc.size(); ++j) {
      out.max_dx_quadprog = std::max(out.max_dx_quadprog, std::fabs(xc[j] - xq[size_t(j)]));
      out.max_dx_default = std::max(out.max_dx_default, std::fabs(xc[j] - xd[size_t(j)]));
    }
  };
  time_against_daqp(
      shapes, dense, x.data(), [&](size_t i) { return core(i, true); }, [&](size_t i) { return core(i, false); }, check,
      1e-9 * (1 + u_max + du), reps, min_s, out);
#endif
  return out;
}

struct ConstrainedResult {
  double fraction, peak_u, peak_du, peak_du_amplitude, u_max, du_max, inactive;
  Interleaved steps;  // unconstrained, inactive bounds, binding bounds: whole replays
  double clock_overhead_ns;
  int step_reps;
  long long steps_per_rep;
  double pooled_median, pooled_p99, pooled_p999, pooled_max;  // every timed step, every repetition
  double sample_median_mean, worst_sample_median;             // per (k, t): median over repetitions
  Index worst_k, worst_t;
  double active_median, active_worst, inactive_median, inactive_worst;  // per-sample medians, split
  std::vector<double> active_per_batch, amplitude_per_batch, rate_per_batch;
  double iter_mean = 0;
  int iter_max = 0, unsolved = 0;
  long long relaxed = 0;
  Index qp_batch = 0;
  int qp_count = 0;
  double qp_median = 0, qp_max = 0, qp_mean = 0;
  int check_count = 0;
  double check_median = 0;
  std::vector<Index> qp_samples;  // the samples t of those QPs
  double replay_diff, inactive_diff, mirror_diff, ep_last, ep_last_unconstrained;
  QpVsDaqp daqp;  // the same QPs solved by DAQP (compare_with_daqp)
};

// The constrained step on a paper case (fixed sizes, double). Bounds that never bind (+-inactive)
// and bounds that bind: u_max = -u_min = fraction x the peak |u| of the converged unconstrained run
// (its last iteration), du_max = fraction x the peak |u(t) - u(t-1)| (u(-1) = 0) of the last
// iteration of the run with those amplitude bounds alone.
template <int n, int m, int N, int M>
ConstrainedResult bench_constrained(const ipilc::PaperCase& pc, Index K, int reps, double min_s, int step_reps) {
  using Lib = Library<double, n, m, N, M, ipilc::QpLimiter>;
  using Plain = Library<double, n, m, N, M>;
  using Sz = ipilc::Sizes<double, n, m, N, M>;
  const Index T = pc.T;
  ConstrainedResult out{};
  out.fraction = 0.6;
  out.inactive = 1e9;

  // The converged unconstrained run, and the bounds derived from it.
  Plain plain(pc);
  const Recording rec = record(plain, K);
  out.ep_last_unconstrained = rec.ep.back();
  for (Index t = 0; t < T; ++t) {
    const double u = rec.u[(K - 1) * T + t], prev = t > 0 ? rec.u[(K - 1) * T + t - 1] : 0.0;
    out.peak_u = std::max(out.peak_u, std::fabs(u));
    out.peak_du = std::max(out.peak_du, std::fabs(u - prev));
  }
  out.u_max = out.fraction * out.peak_u;
  const double big = out.inactive, neg_big = -out.inactive, lo = -out.u_max, hi = out.u_max;
  // The rate bound from the run with the amplitude bounds alone: the saturated inputs move less than
  // the unconstrained ones, so a fraction of those would not bind.
  ipilc::Constraints<double> amplitude;
  amplitude.u_min = {&lo, 1};
  amplitude.u_max = {&hi, 1};
  {
    Lib alib(pc);
    alib.limits = &amplitude;
    const Recording arec = record(alib, K);
    for (Index t = 0; t < T; ++t) {
      const double u = arec.u[(K - 1) * T + t], prev = t > 0 ? arec.u[(K - 1) * T + t - 1] : 0.0;
      out.peak_du_amplitude = std::max(out.peak_du_amplitude, std::fabs(u - prev));
    }
  }
  out.du_max = out.fraction * out.peak_du_amplitude;
  const double dmax = out.du_max;
  ipilc::Constraints<double> loose, tight;
  loose.u_min = {&neg_big, 1};
  loose.u_max = {&big, 1};
  loose.du_max = {&big, 1};
  tight.u_min = {&lo, 1};
  tight.u_max = {&hi, 1};
  tight.du_max = {&dmax, 1};

  // Inactive bounds: the same inputs as the unconstrained step, bit for bit.
  const std::vector<double> ys(rec.y.begin(), rec.y.end());
  typename Plain::Ctl pctl;
  plain.restart();
  plain.setup(pctl);
  Lib loose_lib(pc);
  loose_lib.limits = &loose;
  typename Lib::Ctl lctl;
  loose_lib.restart();
  loose_lib.setup(lctl);
  out.inactive_diff = replay(lctl, ys, rec, true);

  // Binding bounds: their own closed loop, replayed (bit for bit).
  Lib lib(pc);
  lib.limits = &tight;
  const Recording crec = record(lib, K);
  out.ep_last = crec.ep.back();
  const std::vector<double> cys(crec.y.begin(), crec.y.end());
  typename Lib::Ctl ctl;
  lib.restart();
  lib.setup(ctl);
  out.replay_diff = replay(ctl, cys, crec, true);

  // Whole replays, interleaved: ns per step of the three.
  const long long samples = (long long)(K * T);
  out.steps = time_interleaved({[&] {
                                  plain.restart();
                                  replay(pctl, ys, rec, false);
                                },
                                [&] {
                                  loose_lib.restart();
                                  replay(lctl, ys, rec, false);
                                },
                                [&] {
                                  lib.restart();
                                  replay(ctl, cys, crec, false);
                                }},
                               samples, reps, min_s);

  // Each sample's QP recomputed beside the controller, from the batch memory and the gains, as
  // QpLimiter::bound forms it (untimed): which samples break a bound (the QP runs), how many
  // iterations it takes, and the problems of one batch to time alone. Checked against the
  // controller's inputs.
  ipilc::Gains<double, n, m, N, M, true> gains;
  if (gains.compute(lib.model, ipilc::tuning_of<double, N, M>(pc), T, true) != ipilc::Status::ok) std::abort();
  ipilc::SampleQp<double, M> qp;
  qp.reserve(pc.M);
  typename ipilc::SampleQp<double, M>::Hint hint;  // as the controller's: per batch
  hint.reserve(pc.M);
  typename Sz::ScratchM x;
  x.setZero(pc.M);
  std::vector<char> active(size_t(K * T), 0);
  std::vector<SampleProblem<M>> problems;  // every sample of every batch
  long long iters = 0, qps = 0;
  lib.restart();
  lib.setup(ctl);
  ipilc::VectorMap<double> r(lib.r.data(), T + 1), y(lib.y.data(), T + 1);
  const double tol = 1e-9 * (1 + out.u_max + out.du_max);
  for (Index k = 0; k < K; ++k) {
    typename Sz::VecA dy = Sz::VecA::Zero(lib.model.order_a());
    typename Sz::VecPastV vp = Sz::VecPastV::Zero(lib.model.order_b() - 1);
    const double* yk = cys.data() + k * (T + 1);
    ctl.begin_batch();
    hint.t = -1;
    double nact = 0, namp = 0, nrate = 0;
    for (Index t = 0; t < T; ++t) {
      const double yold = lib.y[t], up0 = lib.u[t];
      const double u = ctl.step(yk[t]);
      for (Index i = dy.size() - 1; i > 0; --i) dy[i] = dy[i - 1];
      dy[0] = yk[t] - yold;
      const Index h = std::min<Index>(pc.N, T - t), Mt = std::min<Index>(h, pc.M), at = (h - 1) * pc.M;
      const auto e = r.segment(t + 1, h) - y.segment(t + 1, h);
      x[0] = gains.k.col(h - 1).head(h).dot(r.segment(t + 1, h) - y.segment(t + 1, h)) - gains.cy.col(h - 1).dot(dy) -
             gains.cv.col(h - 1).dot(vp);
      for (Index j = 1; j < Mt; ++j) {
        double xj = gains.full.k.col(at + j).head(h).dot(e) - gains.full.cy.col(at + j).dot(dy);
        if constexpr (Sz::mv != 0) xj -= gains.full.cv.col(at + j).dot(vp);
        x[j] = xj;
      }
      SampleProblem<M> p{k, t, Mt, {}, {}, t > 0 ? lib.u[t - 1] : 0.0, false, hint};
      for (Index j = 0; j < Mt; ++j) {
        p.up[j] = j == 0 ? up0 : lib.u[t + j];  // u(t+j, k-1): not yet overwritten
        p.xstar[j] = x[j];
      }
      const ipilc::QpOutcome o =
          qp.solve(ipilc::Limits<double>(tight), t, Mt, p.up, p.u_last, gains.full.J.block(at, 0, Mt, Mt), x, hint);
      const double um = o.untouched ? up0 + x[0] : qp.clamp(up0 + x[0]);
      out.unsolved += !o.solved;
      out.relaxed += o.kept != ipilc::Kept::all;
      out.mirror_diff = std::max(out.mirror_diff, std::fabs(um - u));
      const bool ran = o.kept != ipilc::Kept::all || o.iterations > 0;
      active[size_t(k * T + t)] = ran;
      p.ran = ran;
      problems.push_back(p);
      if (ran) {
        ++nact;
        ++qps;
        iters += o.iterations;
        out.iter_max = std::max(out.iter_max, o.iterations);
      }
      const double prev = t > 0 ? lib.u[t - 1] : 0.0;
      namp += std::fabs(std::fabs(u) - out.u_max) <= tol;
      nrate += std::fabs(std::fabs(u - prev) - out.du_max) <= tol;
      for (Index i = vp.size() - 1; i > 0; --i) vp[i] = vp[i - 1];
      if (vp.size() > 0) vp[0] = u != up0 + p.xstar[0] ? u - up0 : p.xstar[0];  // the applied increment, as bound()
    }
    ctl.end_batch(yk[T]);
    out.active_per_batch.push_back(nact);
    out.amplitude_per_batch.push_back(namp);
    out.rate_per_batch.push_back(nrate);
  }
  out.iter_mean = qps ? double(iters) / double(qps) : 0.0;

  // The QPs of one batch (the last with an active sample), each timed alone: SampleQp::solve from
  // V*, with the factor J of the controller's gains and the hint it had (restored before each
  // repetition: six copies); per QP the median of repetitions.
  // Beside them, for the inactive samples of that batch, solve() finding V* feasible (its early
  // return: the bounds gathered, the rows formed, the slacks checked).
  out.qp_batch = -1;
  for (const auto& p : problems)
    if (p.ran) out.qp_batch = p.k;
  std::vector<double> qp_ns, check_ns;
  for (const auto& p : problems) {
    if (p.k != out.qp_batch) continue;
    const Index h = std::min<Index>(pc.N, T - p.t), at = (h - 1) * pc.M;
    const auto J = gains.full.J.block(at, 0, p.Mt, p.Mt);
    const Timing tq = time_per_sample(
        [&] {
          for (Index j = 0; j < p.Mt; ++j) x[j] = p.xstar[j];
          hint.t = p.hint.t;  // the hint it had (solve rewrites it): box and rate as they were
          for (Index j = 0; j < p.Mt; ++j) {
            hint.box[j] = p.hint.box[j];
            hint.rate[j] = p.hint.rate[j];
          }
          clobber();
          qp.solve(ipilc::Limits<double>(tight), p.t, p.Mt, p.up, p.u_last, J, x, hint);
          sink = x[0];
        },
        1, reps, min_s / 20);
    (p.ran ? qp_ns : check_ns).push_back(tq.median_ns);
    if (p.ran) out.qp_samples.push_back(p.t);
  }
  out.check_count = int(check_ns.size());
  if (!check_ns.empty()) out.check_median = median(check_ns);
  out.qp_count = int(qp_ns.size());
  if (!qp_ns.empty()) {
    out.qp_median = median(qp_ns);
    out.qp_max = *std::max_element(qp_ns.begin(), qp_ns.end());
    out.qp_mean = summarize(qp_ns).mean;
  }
  out.daqp =
      compare_with_daqp<M>(problems, lib.model, ipilc::tuning_of<double, N, M>(pc), gains, tight, pc.N, T, reps, min_s);

  // Per-step times: a steady clock read around every step of step_reps replays of the binding run,
  // less the clock's own cost (the median of back-to-back reads).
  {
    std::vector<double> empty(100000);
    for (double& e : empty) {
      const auto t0 = Clock::now();
      clobber();
      const auto t1 = Clock::now();
      e = double(std::chrono::duration_cast<std::chrono::nanoseconds>(t1 - t0).count());
    }
    out.clock_overhead_ns = median(empty);
  }
  out.step_reps = step_reps;
  out.steps_per_rep = K * T;
  const size_t S = size_t(K * T);
  std::vector<float> per(size_t(step_reps) * S);
  lib.restart();
  lib.setup(ctl);
  double acc = 0;
  for (int rep = -1; rep < step_reps; ++rep) {  // rep -1: warm-up, not kept
    lib.restart();
    for (Index k = 0; k < K; ++k) {
      const double* yk = cys.data() + k * (T + 1);
      ctl.begin_batch();
      for (Index t = 0; t < T; ++t) {
        const auto t0 = Clock::now();
        clobber();
        const double u = ctl.step(yk[t]);
        clobber();
        const auto t1 = Clock::now();
        acc += u;
        if (rep >= 0)
          per[size_t(rep) * S + size_t(k * T + t)] = float(
              double(std::chrono::duration_cast<std::chrono::nanoseconds>(t1 - t0).count()) - out.clock_overhead_ns);
      }
      acc += ctl.end_batch(yk[T]);
    }
  }
  sink = acc;
  {
    std::vector<double> pooled(per.begin(), per.end());
    std::sort(pooled.begin(), pooled.end());
    out.pooled_median = median(pooled);
    out.pooled_p99 = quantile(pooled, 0.99);
    out.pooled_p999 = quantile(pooled, 0.999);
    out.pooled_max = pooled.back();
  }
  std::vector<double> col(step_reps), act, inact;
  out.worst_sample_median = -1e300;
  for (size_t i = 0; i < S; ++i) {
    for (int rep = 0; rep < step_reps; ++rep) col[rep] = per[size_t(rep) * S + i];
    const double md = median(col);
    out.sample_median_mean += md / double(S);
    if (md > out.worst_sample_median) {
      out.worst_sample_median = md;
      out.worst_k = Index(i) / T;
      out.worst_t = Index(i) % T;
    }
    (active[i] ? act : inact).push_back(md);
  }
  if (!act.empty()) {
    out.active_median = median(act);
    out.active_worst = *std::max_element(act.begin(), act.end());
  }
  if (!inact.empty()) {
    out.inactive_median = median(inact);
    out.inactive_worst = *std::max_element(inact.begin(), inact.end());
  }
  return out;
}

void print_summary(const char* key, const std::vector<double>& x, bool last = false) {
  const Summary s = summarize(x);
  std::printf("    \"%s\": {\"mean\": %.4g, \"min\": %.4g, \"max\": %.4g, \"last\": %.4g}%s\n", key, s.mean, s.min,
              s.max, s.last, last ? "" : ",");
}

void print_constrained(const ConstrainedResult& c) {
  const Timing &un = c.steps.t[0], &in = c.steps.t[1], &ac = c.steps.t[2];
  std::printf("  \"constrained\": {\n");
  std::printf("    \"instantiation\": \"Controller<double,2,2,4,3,QpLimiter>\",\n");
  std::printf(
      "    \"bounds\": {\"fraction\": %.4g, \"peak_u_unconstrained\": %.17g, \"peak_du_unconstrained\": %.17g, "
      "\"peak_du_amplitude_bounded\": %.17g, \"u_min\": %.17g, \"u_max\": %.17g, \"du_max\": %.17g, "
      "\"inactive\": %.4g},\n",
      c.fraction, c.peak_u, c.peak_du, c.peak_du_amplitude, -c.u_max, c.u_max, c.du_max, c.inactive);
  std::printf("    \"step_ns\": {\"unconstrained\": %.4g, \"inactive\": %.4g, \"active\": %.4g},\n", un.median_ns,
              in.median_ns, ac.median_ns);
  std::printf("    \"ratio_inactive_vs_unconstrained\": %.4g,\n", c.steps.ratio[1]);
  std::printf("    \"ratio_active_vs_unconstrained\": %.4g,\n", c.steps.ratio[2]);
  std::printf("    \"timings_ns_per_sample\": {\n");
  print_timing("unconstrained", un);
  print_timing("inactive", in);
  print_timing("active", ac, true);
  std::printf("    },\n");
  std::printf(
      "    \"per_step_ns\": {\"method\": \"steady_clock around each step, less the median back-to-back read\", "
      "\"clock_overhead_ns\": %.4g, \"reps\": %d, \"steps_per_rep\": %lld,\n",
      c.clock_overhead_ns, c.step_reps, c.steps_per_rep);
  std::printf("      \"median\": %.4g, \"p99\": %.4g, \"p999\": %.4g, \"max\": %.4g,\n", c.pooled_median, c.pooled_p99,
              c.pooled_p999, c.pooled_max);
  std::printf("      \"sample_median_mean\": %.4g, \"worst_sample_median\": %.4g, \"worst_sample\": [%d, %d],\n",
              c.sample_median_mean, c.worst_sample_median, int(c.worst_k), int(c.worst_t));
  std::printf(
      "      \"active_sample_median\": %.4g, \"active_worst_sample_median\": %.4g, "
      "\"inactive_sample_median\": %.4g, \"inactive_worst_sample_median\": %.4g},\n",
      c.active_median, c.active_worst, c.inactive_median, c.inactive_worst);
  std::printf("    \"samples_per_batch\": {\n");
  print_summary("qp_ran", c.active_per_batch);
  print_summary("at_amplitude_bound", c.amplitude_per_batch);
  print_summary("at_rate_bound", c.rate_per_batch, true);
  std::printf("    },\n");
  std::printf("    \"qp_iterations\": {\"mean\": %.4g, \"max\": %d},\n", c.iter_mean, c.iter_max);
  std::printf(
      "    \"qp_ns\": {\"batch\": %d, \"count\": %d, \"median\": %.4g, \"mean\": %.4g, \"max\": %.4g, \"samples\": [",
      int(c.qp_batch), c.qp_count, c.qp_median, c.qp_mean, c.qp_max);
  for (size_t i = 0; i < c.qp_samples.size(); ++i) std::printf("%s%d", i ? ", " : "", int(c.qp_samples[i]));
  std::printf("]},\n");
  std::printf("    \"qp_feasible_check_ns\": {\"batch\": %d, \"count\": %d, \"median\": %.4g},\n", int(c.qp_batch),
              c.check_count, c.check_median);
  std::printf("    \"relaxed_samples\": %lld, \"ep_last\": %.6g, \"ep_last_unconstrained\": %.3g,\n", c.relaxed,
              c.ep_last, c.ep_last_unconstrained);
  std::printf(
      "    \"checks\": {\"replay_max_du\": %.3g, \"inactive_vs_unconstrained_max_du\": %.3g, "
      "\"qp_mirror_max_du\": %.3g, \"qp_unsolved\": %d}\n",
      c.replay_diff, c.inactive_diff, c.mirror_diff, c.unsolved);
  std::printf("  },\n");
}

// The "qp_vs_daqp" object of the JSON: the SISO sample QP of the binding run, and the Wood-Berry
// sample QPs (6 moves, the box), core against DAQP.
void print_qp_vs_daqp(const QpVsDaqp& s, const QpVsDaqp& w) {
  std::printf("  \"qp_vs_daqp\": {\n");
#ifdef IPILC_BENCH_DAQP_VERSION
  std::printf(
      "    \"daqp\": {\"version\": \"%s\", \"source\": \"C sources of the daqp sdist on PyPI, built with the bench\", ",
      IPILC_BENCH_DAQP_VERSION);
  std::printf("\"settings\": \"defaults, primal_tol %.3g (the _default entries: 1e-6)\"},\n", daqp_primal_tol);
#endif
  if (!s.error.empty()) {
    std::printf("    \"error\": \"%s\"\n  },\n", s.error.c_str());
    return;
  }
  std::printf("    \"siso\": {\"case\": \"constrained (the binding run)\", \"count\": %d, \"batches\": %d, ", s.count,
              s.batches);
  std::printf("\"relaxed\": %d,\n", s.relaxed);
  std::printf("      \"core_ns\": %.4g, \"core_no_hint_ns\": %.4g, \"daqp_ns\": %.4g, \"daqp_quadprog_ns\": %.4g,\n",
              s.core_ns, s.core_cold_ns, s.daqp_ns, s.quadprog_ns);
  std::printf("      \"daqp_default_ns\": %.4g,\n", s.daqp_default_ns);
  std::printf(
      "      \"ratio_daqp_vs_core\": %.4g, \"ratio_daqp_quadprog_vs_core\": %.4g, \"ratio_daqp_default_vs_core\": "
      "%.4g,\n",
      s.ratio, s.ratio_quadprog, s.ratio_default);
  std::printf("      \"iterations\": {\"core_mean\": %.4g, \"daqp_mean\": %.4g, \"daqp_max\": %d},\n", s.core_iter_mean,
              s.daqp_iter_mean, s.daqp_iter_max);
  std::printf("      \"active\": {\"box\": %lld, \"rate\": %lld, \"max_per_qp\": %d},\n", s.box_active, s.rate_active,
              s.active_max);
  std::printf(
      "      \"checks\": {\"max_dx_daqp\": %.3g, \"max_dx_daqp_quadprog\": %.3g, \"max_dx_daqp_default\": %.3g, "
      "\"max_dx_core_no_hint\": %.3g, \"daqp_not_optimal\": %d, \"daqp_quadprog_not_optimal\": %d, "
      "\"daqp_default_not_optimal\": %d}},\n",
      s.max_dx, s.max_dx_quadprog, s.max_dx_default, s.max_dx_cold, s.not_optimal, s.not_optimal_quadprog,
      s.not_optimal_default);
  if (!w.error.empty()) {
    std::printf("    \"wood_berry\": {\"error\": \"%s\"}\n  },\n", w.error.c_str());
    return;
  }
  std::printf("    \"wood_berry\": {\"variables\": 6, \"count\": %d, \"batches\": %d, \"relaxed\": %d,\n", w.count,
              w.batches, w.relaxed);
  std::printf("      \"core_ns\": %.4g, \"ratio_daqp_vs_core\": %.4g, \"ratio_daqp_default_vs_core\": %.4g,\n",
              w.core_ns, w.ratio, w.ratio_default);
  std::printf(
      "      \"box\": {\"u_ss\": [%.6g, %.6g], \"u_min\": [%.6g, %.6g], \"u_max\": [%.6g, %.6g], \"fraction\": "
      "0.05},\n",
      w.u_ss[0], w.u_ss[1], w.u_lo[0], w.u_lo[1], w.u_hi[0], w.u_hi[1]);
  std::printf(
      "      \"daqp_ns\": %.4g, \"daqp_quadprog_ns\": %.4g, \"daqp_default_ns\": %.4g, \"ratio_quadprog_vs_warm\": "
      "%.4g,\n",
      w.daqp_ns, w.quadprog_ns, w.daqp_default_ns, w.ratio_quadprog);
  std::printf("      \"iterations\": {\"core_mean\": %.4g, \"daqp_mean\": %.4g, \"daqp_max\": %d},\n", w.core_iter_mean,
              w.daqp_iter_mean, w.daqp_iter_max);
  std::printf("      \"active\": {\"box\": %lld, \"max_per_qp\": %d},\n", w.box_active, w.active_max);
  std::printf(
      "      \"checks\": {\"max_dx_core_vs_daqp\": %.3g, \"max_dx_warm_vs_quadprog\": %.3g, "
      "\"max_dx_warm_vs_default\": "
      "%.3g, \"kkt_max\": %.3g, \"daqp_not_optimal\": %d, \"daqp_quadprog_not_optimal\": %d, "
      "\"daqp_default_not_optimal\": %d}}\n",
      w.max_dx, w.max_dx_quadprog, w.max_dx_default, w.kkt, w.not_optimal, w.not_optimal_quadprog,
      w.not_optimal_default);
  std::printf("  },\n");
}

}  // namespace

#include "bench_mimo.hpp"  // the multivariable part, on the harness above

int main(int argc, char** argv) {
  int reps = 21;
  double min_s = 0.02;   // at least 20 ms per repetition
  int step_reps = 1000;  // replays of the binding run with every step timed alone
  Index K = 30;
  std::string name = "stable";
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--quick")) {
      reps = 5;
      min_s = 0.002;
      step_reps = 50;
    } else if (!std::strcmp(argv[i], "--reps") && i + 1 < argc) {
      reps = std::atoi(argv[++i]);
    } else if (!std::strcmp(argv[i], "--step-reps") && i + 1 < argc) {
      step_reps = std::atoi(argv[++i]);
    } else if (!std::strcmp(argv[i], "--case") && i + 1 < argc) {
      name = argv[++i];
    } else if (!std::strcmp(argv[i], "--iterations") && i + 1 < argc) {
      K = std::atoi(argv[++i]);
    } else {
      std::fprintf(
          stderr,
          "usage: ipilc_bench [--quick] [--reps R] [--step-reps S] [--case stable|unstable] [--iterations K]\n");
      return 2;
    }
  }
  if (reps < 5) reps = 5;  // medians of at least 5 repetitions
  if (K < 1) K = 1;
  if (step_reps < 5) step_reps = 5;
  const ipilc::PaperCase* pc = nullptr;
  for (const ipilc::PaperCase& c : ipilc::paper_cases)
    if (name == c.name) pc = &c;
  if (!pc) {
    std::fprintf(stderr, "ipilc_bench: no paper case '%s'\n", name.c_str());
    return 2;
  }

  constexpr int D = ipilc::Dynamic;
  const StepResult fd = bench_library<double, 2, 2, 4, 3>(*pc, K, reps, min_s);
  const StepResult ff = bench_library<float, 2, 2, 4, 3>(*pc, K, reps, min_s);
  const StepResult dd = bench_library<double, D, D, D, D>(*pc, K, reps, min_s);

  // The constrained step: bounds that never bind, and bounds that bind.
  const ConstrainedResult cons = bench_constrained<2, 2, 4, 3>(*pc, K, reps, min_s, step_reps);

  // The straightforward form, replayed on the fixed-double recording; its inputs must agree.
  Library<double, 2, 2, 4, 3> lib(*pc);
  const Recording rec = record(lib, K);
  Straightforward sf(*pc, lib.r0);
  const double sf_diff = replay(sf, rec.y, rec, true);
  const Timing sft = time_per_sample(
      [&] {
        sf.restart(lib.r0);
        replay(sf, rec.y, rec, false);
      },
      (long long)(K * pc->T), reps, min_s);

  const int madds = pc->N + 2 + 2 - 1;  // N + n + m - 1 per full-horizon step (conventions §2)
  std::printf("{\n  \"case\": \"%s\", \"T\": %d, \"iterations\": %d, \"repetitions\": %d,\n", pc->name, pc->T, int(K),
              reps);
  std::printf("  \"madds_per_step\": %d,\n", madds);
  std::printf("  \"step_ns\": {\"fixed_double\": %.4g, \"fixed_float\": %.4g, \"dynamic_double\": %.4g},\n",
              fd.step.median_ns, ff.step.median_ns, dd.step.median_ns);
  std::printf("  \"step_ns_straightforward\": %.4g,\n", sft.median_ns);
  std::printf("  \"speedup_fixed_double_vs_straightforward\": %.4g,\n", sft.median_ns / fd.step.median_ns);
  print_constrained(cons);
  print_mimo(K, reps, min_s);
  print_qp_vs_daqp(cons.daqp, wood_berry_daqp(K, reps, min_s));
  std::printf("  \"timings_ns_per_sample\": {\n");
  print_timing("step_fixed_double", fd.step);
  print_timing("step_fixed_float", ff.step);
  print_timing("step_dynamic_double", dd.step);
  print_timing("step_straightforward", sft);
  print_timing("plant_fixed_double", fd.plant);
  print_timing("plant_fixed_float", ff.plant);
  print_timing("plant_dynamic_double", dd.plant);
  print_timing("closed_loop_fixed_double", fd.loop);
  print_timing("closed_loop_fixed_float", ff.loop);
  print_timing("closed_loop_dynamic_double", dd.loop, true);
  std::printf("  },\n");
  // Sanity: the replay reproduces the closed loop exactly; the straightforward form agrees.
  std::printf(
      "  \"checks\": {\"replay_max_du\": [%.3g, %.3g, %.3g], \"straightforward_max_du\": %.3g, "
      "\"ep_last\": [%.3g, %.3g, %.3g]}\n}\n",
      fd.replay_diff, ff.replay_diff, dd.replay_diff, sf_diff, fd.ep_last, ff.ep_last, dd.ep_last);
  return 0;
}
