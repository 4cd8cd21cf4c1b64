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
// Usage: ipilc_bench [--quick] [--reps R] [--case stable|unstable] [--iterations K]
#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "ipilc.hpp"

using ipilc::Index;
using Clock = std::chrono::steady_clock;

namespace {

volatile double sink;  // keeps results observable so that no timed loop is optimized away

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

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

// The library's controller on one paper case, for one instantiation.
template <class Scalar, int n, int m, int N, int M>
struct Library {
  using ScalarT = Scalar;
  static constexpr int nn = n, mm = m;
  using Ctl = ipilc::Controller<Scalar, n, m, N, M>;
  const ipilc::PaperCase& pc;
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
    if (ctl.setup(model, ipilc::tuning_of<Scalar, N, M>(pc), task, batch, ipilc::ReferenceMode::updating,
                  Scalar(pc.lambda0)) != ipilc::Status::ok)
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
  std::vector<double> y, u, r;             // batch memory: y(.,k-1), u(.,k-1), r(.,k)
  std::vector<double> dy, v;                // dy(0..t), v(0..t-1) of this batch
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
        if (c >= 0) A1(j, c) = alpha;
        else if (n + c >= 0) A0(j, n + c) = alpha;
      }
      for (Index l = 1; l <= m; ++l) {  // b_l v(t+1+j-l)
        const Index c = j + 1 - l;     // v(t+c): future when c >= 0, else v_past column m - 1 + c
        if (c >= 0) B1(j, c) = b[l - 1];
        else if (m - 1 + c >= 0) B0(j, m - 1 + c) = b[l - 1];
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
    const Mat G = (A1inv * B1).leftCols(Mh);                  // eq. (18)
    const Vec F = A1inv * (B0 * vp) - A1inv * (A0 * dyp);     // eq. (19)
    const Vec H = Eigen::Map<const Vec>(y.data() + t + 1, h); // eq. (20)
    const Vec rr = Eigen::Map<const Vec>(r.data() + t + 1, h);
    const Mat Qt = Q.topLeftCorner(h, h), St = S.topLeftCorner(Mh, Mh);
    const Mat GtQ = G.transpose() * Qt;
    const Mat K = (GtQ * G + St).llt().solve(GtQ);           // eq. (22)
    const double vt = K.row(0).dot(rr - F - H);               // eq. (23)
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
  out.step = time_per_sample([&] { lib.restart(); replay(ctl, ys, rec, false); }, samples, reps, min_s);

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
  std::printf("    \"%s\": {\"median\": %.4g, \"min\": %.4g, \"max\": %.4g, \"reps\": %d, \"samples_per_rep\": %lld}%s\n",
              key, t.median_ns, t.min_ns, t.max_ns, t.reps, t.samples_per_rep, last ? "" : ",");
}

}  // namespace

int main(int argc, char** argv) {
  int reps = 21;
  double min_s = 0.02;  // at least 20 ms per repetition
  Index K = 30;
  std::string name = "stable";
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--quick")) {
      reps = 5;
      min_s = 0.002;
    } else if (!std::strcmp(argv[i], "--reps") && i + 1 < argc) {
      reps = std::atoi(argv[++i]);
    } else if (!std::strcmp(argv[i], "--case") && i + 1 < argc) {
      name = argv[++i];
    } else if (!std::strcmp(argv[i], "--iterations") && i + 1 < argc) {
      K = std::atoi(argv[++i]);
    } else {
      std::fprintf(stderr, "usage: ipilc_bench [--quick] [--reps R] [--case stable|unstable] [--iterations K]\n");
      return 2;
    }
  }
  if (reps < 5) reps = 5;  // medians of at least 5 repetitions
  if (K < 1) K = 1;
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

  // The straightforward form, replayed on the fixed-double recording; its inputs must agree.
  Library<double, 2, 2, 4, 3> lib(*pc);
  const Recording rec = record(lib, K);
  Straightforward sf(*pc, lib.r0);
  const double sf_diff = replay(sf, rec.y, rec, true);
  const Timing sft = time_per_sample([&] { sf.restart(lib.r0); replay(sf, rec.y, rec, false); },
                                     (long long)(K * pc->T), reps, min_s);

  const int madds = pc->N + 2 + 2 - 1;  // N + n + m - 1 per full-horizon step (conventions §2)
  std::printf("{\n  \"case\": \"%s\", \"T\": %d, \"iterations\": %d, \"repetitions\": %d,\n", pc->name, pc->T,
              int(K), reps);
  std::printf("  \"madds_per_step\": %d,\n", madds);
  std::printf("  \"step_ns\": {\"fixed_double\": %.4g, \"fixed_float\": %.4g, \"dynamic_double\": %.4g},\n",
              fd.step.median_ns, ff.step.median_ns, dd.step.median_ns);
  std::printf("  \"step_ns_straightforward\": %.4g,\n", sft.median_ns);
  std::printf("  \"speedup_fixed_double_vs_straightforward\": %.4g,\n", sft.median_ns / fd.step.median_ns);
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
  std::printf("  \"checks\": {\"replay_max_du\": [%.3g, %.3g, %.3g], \"straightforward_max_du\": %.3g, "
              "\"ep_last\": [%.3g, %.3g, %.3g]}\n}\n",
              fd.replay_diff, ff.replay_diff, dd.replay_diff, sf_diff, fd.ep_last, ff.ep_last, dd.ep_last);
  return 0;
}
