// ipilc_bench's multivariable part (docs/mimo.md): the Wood-Berry step at fixed sizes (double and
// float), replayed on a recorded closed loop as the SISO step is; beside it, the step's multiply-adds
// nu (N ny + n ny + (m-1) nu) done as one fixed-size Eigen matrix-vector product in the same run
// (the ratio is the figure), a straightforward per-sample form of the block equations (every
// matrix formed every sample, Eigen::Dynamic), and ns per step against ny = nu = 1..4 at N = 10,
// M = 3. Included by bench.cpp (its harness: time_per_sample, sink).
#pragma once

#include <cstdio>
#include <random>
#include <vector>

#include "ipilc.hpp"
#include "ipilc/detail/wood_berry.hpp"

namespace {

constexpr int DYN = ipilc::Dynamic;

// A closed loop of K batches of a controller against a plant, its outputs recorded (time-major),
// and a replay of the controller alone on them.
template <class Ctl, class Plant>
struct MimoLoop {
  using Scalar = typename Plant::Model::Sz::Scalar;
  Index T, ny, nu, K;
  std::vector<Scalar> y, u, r, r0, ys, us;

  MimoLoop(Index T_, Index ny_, Index nu_, Index K_) : T(T_), ny(ny_), nu(nu_), K(K_) {}

  ipilc::Batch<Scalar> batch() { return {y.data(), u.data(), r.data(), T, ipilc::Channels{ny, nu}}; }
  void restart() {
    std::fill(y.begin(), y.end(), Scalar(0));
    std::fill(u.begin(), u.end(), Scalar(0));
    r = r0;
  }

  void record(Ctl& ctl, Plant& plant) {
    ys.assign(size_t(K * (T + 1) * ny), Scalar(0));
    us.assign(size_t(K * T * nu), Scalar(0));
    for (Index k = 0; k < K; ++k) {
      ctl.begin_batch();
      plant.reset();
      for (Index t = 0; t <= T; ++t) {
        Scalar* yt = ys.data() + (k * (T + 1) + t) * ny;
        plant.output(nullptr, yt);
        if (t == T) break;
        Scalar* ut = us.data() + (k * T + t) * nu;
        ctl.step(yt, ut);
        plant.input(ut);
      }
      ctl.end_batch(ys.data() + (k * (T + 1) + T) * ny);
    }
  }

  double replay(Ctl& ctl, bool compare) {
    double diff = 0, acc = 0;
    Scalar ut[8];
    for (Index k = 0; k < K; ++k) {
      ctl.begin_batch();
      for (Index t = 0; t < T; ++t) {
        ctl.step(ys.data() + (k * (T + 1) + t) * ny, ut);
        for (Index i = 0; i < nu; ++i) {
          if (compare) diff = std::max(diff, double(std::fabs(ut[i] - us[size_t((k * T + t) * nu + i)])));
          acc += double(ut[i]);
        }
      }
      acc += double(ctl.end_batch(ys.data() + (k * (T + 1) + T) * ny));
    }
    sink = acc;
    return diff;
  }
};

// The Wood-Berry named case in Scalar at its fixed sizes (ipilc::WoodBerryLoop, set up on the
// loop's batch memory): the replayed step, ns per sample.
template <class Scalar>
Timing wood_berry_step(Index K, int reps, double min_s, double& max_du) {
  using WB = ipilc::WoodBerry;
  using Case = ipilc::WoodBerryLoop<Scalar>;
  using Ctl = typename Case::Ctl;
  MimoLoop<Ctl, typename Case::Plant> loop(WB::T, 2, 2, K);
  loop.y.assign(size_t(2 * (WB::T + 1)), Scalar(0));
  loop.u.assign(size_t(2 * WB::T), Scalar(0));
  loop.r.assign(size_t(2 * (WB::T + 1)), Scalar(0));
  Case wb;
  Ctl& ctl = wb.ctl;
  if (wb.setup(loop.batch()) != ipilc::Status::ok) std::abort();
  loop.r0 = loop.r;
  auto& plant = wb.plant;
  loop.record(ctl, plant);
  loop.restart();
  if (wb.setup(loop.batch()) != ipilc::Status::ok) std::abort();
  max_du = loop.replay(ctl, true);
  return time_per_sample(
      [&] {
        loop.restart();
        loop.replay(ctl, false);
      },
      (long long)(K * WB::T), reps, min_s);
}

// The step's multiply-adds as one fixed-size matrix-vector product, nu x L with L = N ny + n ny +
// (m-1) nu (Wood-Berry: 2 x 46), on inputs that change every sample.
template <class Scalar, int rows, int cols>
Timing matvec(long long samples, int reps, double min_s) {
  Eigen::Matrix<Scalar, rows, cols> K = Eigen::Matrix<Scalar, rows, cols>::Random();
  Eigen::Matrix<Scalar, cols, 1> x = Eigen::Matrix<Scalar, cols, 1>::Random();
  return time_per_sample(
      [&] {
        Scalar acc = 0;
        for (long long s = 0; s < samples; ++s) {
          const Eigen::Matrix<Scalar, rows, 1> v = K * x;
          acc += v.sum();
          x[s % cols] += Scalar(1e-9) * v[0];  // the next product depends on this one
        }
        sink = double(acc);
      },
      samples, reps, min_s);
}

// The straightforward per-sample block form of eqs. (19)-(23) for ny outputs, nu inputs: A0, A1,
// B0, B1, A1^-1, G, F and K formed every sample (Eigen::Dynamic, heap allowed); the benchmark's
// reference, not library code. Same reference update and error as the library.
struct StraightforwardMimo {
  using Mat = Eigen::MatrixXd;
  using Vec = Eigen::VectorXd;
  Mat a, b;  // stacked blocks, (n ny) x ny and (m ny) x nu
  Index ny, nu, n, m, N, M, T;
  Mat Q, S;
  std::vector<int> times, outputs;
  double lambda0;
  std::vector<double> y, u, r;
  std::vector<double> dy, v;  // dy(0..t), v(0..t-1) of this batch, ny and nu a sample
  Index t = 0;

  void begin_batch() {
    t = 0;
    dy.clear();
    v.clear();
  }
  void measure(Index tau, const double* yt) {
    for (Index j = 0; j < ny; ++j) {
      dy.push_back(yt[j] - y[size_t(tau * ny + j)]);
      y[size_t(tau * ny + j)] = yt[j];
      bool critical = false;
      for (size_t i = 0; i < times.size(); ++i) critical = critical || (times[i] == tau && outputs[i] == j);
      if (!critical && tau >= 1) r[size_t(tau * ny + j)] += lambda0 * (r[size_t(tau * ny + j)] - yt[j]);
    }
  }
  void step(const double* yt, double* ut) {
    measure(t, yt);
    const Index h = std::min(N, T - t), Mh = std::min(M, h);
    Mat A0 = Mat::Zero(h * ny, n * ny), A1 = Mat::Zero(h * ny, h * ny);
    Mat B0 = Mat::Zero(h * ny, (m - 1) * nu), B1 = Mat::Zero(h * ny, h * nu);
    for (Index j = 0; j < h; ++j) {
      for (Index i = 0; i <= n; ++i) {  // A_i dy(t+1+j-i), A_0 = I
        const Mat Ai = i == 0 ? Mat(Mat::Identity(ny, ny)) : Mat(a.block((i - 1) * ny, 0, ny, ny));
        const Index c = j - i;
        if (c >= 0)
          A1.block(j * ny, c * ny, ny, ny) = Ai;
        else if (n + c >= 0)
          A0.block(j * ny, (n + c) * ny, ny, ny) = Ai;
      }
      for (Index l = 1; l <= m; ++l) {  // B_l v(t+1+j-l)
        const Index c = j + 1 - l;
        if (c >= 0)
          B1.block(j * ny, c * nu, ny, nu) = b.block((l - 1) * ny, 0, ny, nu);
        else if (m - 1 + c >= 0)
          B0.block(j * ny, (m - 1 + c) * nu, ny, nu) = b.block((l - 1) * ny, 0, ny, nu);
      }
    }
    Vec dyp = Vec::Zero(n * ny), vp = Vec::Zero((m - 1) * nu);
    for (Index c = 0; c < n; ++c)
      for (Index j = 0; j < ny; ++j) {
        const Index tau = t - n + 1 + c;
        if (tau >= 0) dyp[c * ny + j] = dy[size_t(tau * ny + j)];
      }
    for (Index c = 0; c + 1 < m; ++c)
      for (Index i = 0; i < nu; ++i) {
        const Index tau = t - m + 1 + c;
        if (tau >= 0) vp[c * nu + i] = v[size_t(tau * nu + i)];
      }
    const Mat A1inv = A1.triangularView<Eigen::Lower>().solve(Mat::Identity(h * ny, h * ny));
    const Mat G = (A1inv * B1).leftCols(Mh * nu);                          // eq. (18)
    const Vec F = A1inv * (B0 * vp) - A1inv * (A0 * dyp);                  // eq. (19)
    const Vec H = Eigen::Map<const Vec>(y.data() + (t + 1) * ny, h * ny);  // eq. (20)
    const Vec rr = Eigen::Map<const Vec>(r.data() + (t + 1) * ny, h * ny);
    const Mat Qt = Q.topLeftCorner(h * ny, h * ny), St = S.topLeftCorner(Mh * nu, Mh * nu);
    const Mat GtQ = G.transpose() * Qt;
    const Mat K = (GtQ * G + St).llt().solve(GtQ);  // eq. (22)
    const Vec V = K.topRows(nu) * (rr - F - H);     // eq. (23)
    for (Index i = 0; i < nu; ++i) {
      v.push_back(V[i]);
      u[size_t(t * nu + i)] += V[i];
      ut[i] = u[size_t(t * nu + i)];
    }
    ++t;
  }
};

// Wood-Berry through the straightforward form, on the recorded outputs: ns per sample, max |du|.
Timing wood_berry_straightforward(Index K, int reps, double min_s, double& max_du) {
  using WB = ipilc::WoodBerry;
  const auto model = ipilc::wood_berry_first_order<double>();
  StraightforwardMimo sf{model.a,
                         model.b,
                         2,
                         2,
                         WB::n1,
                         WB::m1,
                         WB::N,
                         WB::M,
                         WB::T,
                         Eigen::MatrixXd::Identity(30, 30),
                         Eigen::MatrixXd::Identity(6, 6) * WB::S,
                         std::vector<int>(WB::times, WB::times + WB::s),
                         std::vector<int>(WB::outputs, WB::outputs + WB::s),
                         WB::lambda0,
                         {},
                         {},
                         {},
                         {},
                         {}};
  sf.Q *= WB::Q;
  // The recording: the library's closed loop (its outputs are what the straightforward form replays).
  using Case = ipilc::WoodBerryLoop<double>;
  MimoLoop<Case::Ctl, Case::Plant> loop(WB::T, 2, 2, K);
  loop.y.assign(size_t(2 * (WB::T + 1)), 0.0);
  loop.u.assign(size_t(2 * WB::T), 0.0);
  loop.r.assign(size_t(2 * (WB::T + 1)), 0.0);
  Case wb;
  if (wb.setup(loop.batch()) != ipilc::Status::ok) std::abort();
  loop.r0 = loop.r;
  loop.record(wb.ctl, wb.plant);
  const auto replay = [&](bool compare) {
    sf.y.assign(size_t(2 * (WB::T + 1)), 0.0);
    sf.u.assign(size_t(2 * WB::T), 0.0);
    sf.r = loop.r0;
    for (int i = 0; i < WB::s; ++i) sf.r[size_t(WB::times[i] * 2 + WB::outputs[i])] = WB::values[i];
    double diff = 0, acc = 0, ut[2];
    for (Index k = 0; k < K; ++k) {
      sf.begin_batch();
      for (Index t = 0; t < WB::T; ++t) {
        sf.step(loop.ys.data() + (k * (WB::T + 1) + t) * 2, ut);
        for (Index i = 0; i < 2; ++i) {
          if (compare) diff = std::max(diff, std::fabs(ut[i] - loop.us[size_t((k * WB::T + t) * 2 + i)]));
          acc += ut[i];
        }
      }
      sf.measure(WB::T, loop.ys.data() + (k * (WB::T + 1) + WB::T) * 2);
    }
    sink = acc;
    return diff;
  };
  max_du = replay(true);
  return time_per_sample([&] { replay(false); }, (long long)(K * WB::T), reps, min_s);
}

// ns per step of a random stable k x k model (n = 1, m = 2) at N = 10, M = 3, fixed sizes.
template <int k>
double scaling_step(Index K, int reps, double min_s) {
  constexpr int T = 60, N = 10, M = 3;
  using Ctl = ipilc::Controller<double, 1, 2, N, M, ipilc::NoLimiter, k, k>;
  using Plant = ipilc::CarimaPlant<double, 1, 2, k, k>;
  std::mt19937 rng(20261221 + k);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  typename Ctl::Model model;
  model.a.setZero();
  model.b.setZero();
  for (int j = 0; j < k; ++j) {
    model.a(j, j) = -0.8;
    for (int i = 0; i < k; ++i) model.b(j, i) = (i == j ? 1.0 : 0.3) * (1.0 + 0.2 * uni(rng));
    for (int i = 0; i < k; ++i) model.b(k + j, i) = 0.5 * model.b(j, i);
  }
  std::vector<int> times, outputs;
  std::vector<double> values;
  for (int t : {20, 40, 60})
    for (int j = 0; j < k; ++j) {
      times.push_back(t);
      outputs.push_back(j);
      values.push_back(j % 2 ? -1.0 : 1.0);
    }
  const ipilc::Task<double> task{times.data(), values.data(), Index(times.size()), T, outputs.data(), k};
  MimoLoop<Ctl, Plant> loop(T, k, k, K);
  loop.y.assign(size_t(k * (T + 1)), 0.0);
  loop.u.assign(size_t(k * T), 0.0);
  loop.r.assign(size_t(k * (T + 1)), 0.0);
  ipilc::Batch<double> b = loop.batch();
  ipilc::initial_reference(ipilc::InitialReference::smooth, task, b.r);
  loop.r0 = loop.r;
  typename Ctl::TuningT tuning;
  tuning.Q = Ctl::TuningT::Sz::MatQ::Identity();
  tuning.S = Ctl::TuningT::Sz::MatS::Identity();
  Ctl ctl;
  if (ctl.setup(model, tuning, task, loop.batch()) != ipilc::Status::ok) std::abort();
  Plant plant(model);
  loop.record(ctl, plant);
  loop.restart();
  if (ctl.setup(model, tuning, task, loop.batch()) != ipilc::Status::ok) std::abort();
  return time_per_sample(
             [&] {
               loop.restart();
               loop.replay(ctl, false);
             },
             (long long)(K * T), reps, min_s)
      .median_ns;
}

// The Wood-Berry sample QPs, the core's multivariable QP (SampleQp<double, M, nu>) against DAQP. The
// QP is the core's, in the M nu = 6 moves of a sample: minimise
// (V - V*)' W (V - V*), W = G_t'Q_tG_t + S_t of the controller's model (horizon_metric), subject to
// each input inside its box at t..t+M_t-1: u_ss,i -+ 5 % of |u_ss,i|, u_ss the steady inputs of the
// set point (1, -1) (the research code's bounds, ipilc::wood_berry_box). The QPs are formed from the
// recorded unconstrained closed loop, a set of binding QPs of this size, metric and bound
// structure: at sample t of batch k >= 1, u(t+j,k-1) is the previous batch's input moved into the
// box (as a constrained loop would have applied it) and V*_j = u(t+j,k) - u(t+j,k-1), the
// unconstrained law's learning move; those where u(t+j,k-1) + V*_j leaves the box are kept. They
// are not the sequence a constrained controller meets, so the core solves each without a warm
// start (its hint is the previous sample's active set), DAQP with its working set carried over
// from the previous QP, as in compare_with_daqp (QpVsDaqp). Checked: the core's x against DAQP's,
// DAQP's against its own one-shot solve, and the box QP's optimality conditions (inside the box;
// the gradient Hx + f zero on the free moves, of the right sign at a bound).
QpVsDaqp wood_berry_daqp(Index K, int reps, double min_s) {
  QpVsDaqp out;
#ifndef IPILC_BENCH_DAQP_VERSION
  (void)K, (void)reps, (void)min_s;
  out.error = IPILC_BENCH_DAQP_ERROR;
#else
  using WB = ipilc::WoodBerry;
  constexpr Index ny = 2, nu = 2, T = WB::T, N = WB::N, M = WB::M;
  using Case = ipilc::WoodBerryLoop<double>;
  MimoLoop<Case::Ctl, Case::Plant> loop(T, ny, nu, K);
  loop.y.assign(size_t(ny * (T + 1)), 0.0);
  loop.u.assign(size_t(nu * T), 0.0);
  loop.r.assign(size_t(ny * (T + 1)), 0.0);
  Case wb;
  if (wb.setup(loop.batch()) != ipilc::Status::ok) std::abort();
  loop.record(wb.ctl, wb.plant);
  // The steady inputs: the column's static gains times u_ss = the set point.
  Eigen::Matrix2d G0;
  G0 << WB::gain[0][0], WB::gain[0][1], WB::gain[1][0], WB::gain[1][1];
  const Eigen::Vector2d uss = G0.partialPivLu().solve(Eigen::Vector2d(WB::values[0], WB::values[1]));
  ipilc::wood_berry_box(out.u_lo, out.u_hi);
  for (int i = 0; i < 2; ++i) out.u_ss[i] = uss[i];
  const auto model = ipilc::wood_berry_first_order<double>();
  const Eigen::MatrixXd Q = WB::Q * Eigen::MatrixXd::Identity(N * ny, N * ny);
  const Eigen::MatrixXd S = WB::S * Eigen::MatrixXd::Identity(M * nu, M * nu);
  std::vector<daqp_bench::Shape> shapes(static_cast<size_t>(N));
  std::vector<Eigen::MatrixXd> factors(static_cast<size_t>(N));  // the core's J = L^-T per horizon
  for (Index h = 1; h <= N; ++h) {
    const Index Mh = std::min<Index>(h, M);
    const Eigen::MatrixXd W = horizon_metric(model, Q, S, h, Mh);
    shapes[size_t(h - 1)].n = int(Mh * nu);
    shapes[size_t(h - 1)].H.assign(W.data(), W.data() + W.size());
    factors[size_t(h - 1)].resize(Mh * nu, Mh * nu);
    ipilc::inverse_factor(Eigen::LLT<Eigen::MatrixXd>(W), factors[size_t(h - 1)]);
  }
  std::vector<daqp_bench::Problem> dense;
  std::vector<Eigen::VectorXd> xstars, ups;  // the core's V* and u(t+j,k-1) of each
  std::vector<Index> batches;
  const auto u_of = [&](Index k, Index t, Index i) { return double(loop.us[size_t((k * T + t) * nu + i)]); };
  for (Index k = 1; k < K; ++k)
    for (Index t = 0; t < T; ++t) {
      const Index h = std::min<Index>(N, T - t), Mh = std::min<Index>(h, M);
      const daqp_bench::Shape& s = shapes[size_t(h - 1)];
      Eigen::VectorXd xs(Mh * nu), up(Mh * nu);
      bool outside = false;
      for (Index j = 0; j < Mh; ++j)
        for (Index i = 0; i < nu; ++i) {
          const double prev = u_of(k - 1, t + j, i);
          up[j * nu + i] = std::min(std::max(prev, out.u_lo[i]), out.u_hi[i]);
          xs[j * nu + i] = u_of(k, t + j, i) - prev;
          const double u = up[j * nu + i] + xs[j * nu + i];
          outside = outside || u < out.u_lo[i] || u > out.u_hi[i];
        }
      if (!outside) continue;
      daqp_bench::Problem d;
      d.shape = int(h - 1);
      Eigen::Map<const Eigen::MatrixXd> W(s.H.data(), s.n, s.n);
      const Eigen::VectorXd f = -(W * xs);
      d.f.assign(f.data(), f.data() + f.size());
      for (Index j = 0; j < Mh; ++j)
        for (Index i = 0; i < nu; ++i) {
          d.lower.push_back(out.u_lo[i] - up[j * nu + i]);
          d.upper.push_back(out.u_hi[i] - up[j * nu + i]);
        }
      dense.push_back(std::move(d));
      xstars.push_back(xs);
      ups.push_back(up);
      if (batches.empty() || batches.back() != k) batches.push_back(k);
    }
  out.count = int(dense.size());
  out.batches = int(batches.size());
  if (dense.empty()) {
    out.error = "no Wood-Berry sample QP with a binding bound";
    return out;
  }
  // The core: the box per input (1 value each at every sample), the sample QP of 2 inputs.
  const ipilc::Constraints<double> box{{out.u_lo, nu}, {out.u_hi, nu}, {}, {}};
  const ipilc::Limits<double> lim(box, nu);
  ipilc::SampleQp<double, M, nu> qp;
  qp.reserve(M, nu);
  Eigen::Matrix<double, M * nu, 1> x;
  const double rest[nu] = {0.0, 0.0};  // u(t-1,k): no rate bound here, so never read
  const auto core = [&](size_t q) {
    const Index n = xstars[q].size();
    for (Index j = 0; j < n; ++j) x[j] = xstars[q][j];
    clobber();
    return qp.solve(lim, 0, n / nu, ups[q].data(), rest, factors[size_t(dense[q].shape)], x);
  };
  // DAQP's warm x against its one-shot and its default-tolerance ones, and the box QP's optimality
  // conditions at it.
  const double tol = 1e-9;
  const auto check = [&](size_t q, const Eigen::VectorXd&, const std::vector<double>& xw, const std::vector<double>& xq,
                         const std::vector<double>& xd) {
    const daqp_bench::Shape& s = shapes[size_t(dense[q].shape)];
    Eigen::Map<const Eigen::MatrixXd> W(s.H.data(), s.n, s.n);
    Eigen::Map<const Eigen::VectorXd> xv(xw.data(), s.n), f(dense[q].f.data(), s.n);
    const Eigen::VectorXd g = W * xv + f;
    for (int i = 0; i < s.n; ++i) {
      const size_t u = size_t(i);
      out.max_dx_quadprog = std::max(out.max_dx_quadprog, std::fabs(xw[u] - xq[u]));
      out.max_dx_default = std::max(out.max_dx_default, std::fabs(xw[u] - xd[u]));
      const bool at_lo = xw[u] <= dense[q].lower[u] + tol, at_hi = xw[u] >= dense[q].upper[u] - tol;
      const double stationary = at_lo ? std::max(0.0, -g[i]) : at_hi ? std::max(0.0, g[i]) : std::fabs(g[i]);
      const double feasible = std::max({0.0, dense[q].lower[u] - xw[u], xw[u] - dense[q].upper[u]});
      out.kkt = std::max({out.kkt, stationary, feasible});
    }
  };
  time_against_daqp(shapes, dense, x.data(), core, nullptr, check, tol, reps, min_s, out);
#endif
  return out;
}

// The "mimo" object of the JSON.
void print_mimo(Index K, int reps, double min_s) {
  using WB = ipilc::WoodBerry;
  constexpr int L = WB::N * 2 + WB::n1 * 2 + (WB::m1 - 1) * 2;  // 46: a row of the step
  double du_d = 0, du_f = 0, du_s = 0;
  const Timing d = wood_berry_step<double>(K, reps, min_s, du_d);
  const Timing f = wood_berry_step<float>(K, reps, min_s, du_f);
  const Timing md = matvec<double, 2, L>((long long)(K * WB::T), reps, min_s);
  const Timing mf = matvec<float, 2, L>((long long)(K * WB::T), reps, min_s);
  const Timing sf = wood_berry_straightforward(K, reps, min_s, du_s);
  const double s1 = scaling_step<1>(K, reps, min_s), s2 = scaling_step<2>(K, reps, min_s),
               s3 = scaling_step<3>(K, reps, min_s), s4 = scaling_step<4>(K, reps, min_s);
  std::printf("  \"mimo\": {\"case\": \"wood-berry\", \"madds_per_step\": %d,\n", 2 * L);
  std::printf("    \"step_ns\": {\"fixed_double\": %.4g, \"fixed_float\": %.4g},\n", d.median_ns, f.median_ns);
  std::printf("    \"matvec_ns\": {\"double\": %.4g, \"float\": %.4g},\n", md.median_ns, mf.median_ns);
  std::printf("    \"ratio_step_to_matvec\": {\"double\": %.4g, \"float\": %.4g},\n", d.median_ns / md.median_ns,
              f.median_ns / mf.median_ns);
  std::printf("    \"step_ns_straightforward\": %.4g, \"speedup_vs_straightforward\": %.4g,\n", sf.median_ns,
              sf.median_ns / d.median_ns);
  std::printf("    \"scaling_N10_M3_ns\": {\"1\": %.4g, \"2\": %.4g, \"3\": %.4g, \"4\": %.4g},\n", s1, s2, s3, s4);
  std::printf("    \"checks\": {\"replay_max_du\": [%.3g, %.3g], \"straightforward_max_du\": %.3g}},\n", du_d, du_f,
              du_s);
}

}  // namespace
