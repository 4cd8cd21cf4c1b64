// DAQP's C API behind bench_daqp.hpp (see there).
#include "bench_daqp.hpp"

#include <cstdlib>

#include "api.h"    // each of DAQP's headers declares itself extern "C"
#include "utils.h"  // daqp_update_ldp

namespace daqp_bench {

struct Solver::Impl {
  std::vector<Shape> shapes;
  std::vector<Problem> problems;
  DAQPSettings settings;
  std::vector<DAQPProblem> qp;      // one per shape, its f and bounds pointed at each problem in turn
  std::vector<DAQPWorkspace> work;  // one per shape, set up once
  std::vector<std::vector<double>> xw, xq, lam;
  std::vector<int> flag_w, flag_q, iter_w;
};

namespace {
DAQPProblem problem_of(Shape& s, Problem& p) {
  DAQPProblem qp{};
  qp.n = s.n;
  qp.m = s.n + s.rows;
  qp.ms = s.n;
  qp.H = s.H.data();
  qp.f = p.f.data();
  qp.A = s.rows ? s.A.data() : nullptr;
  qp.bupper = p.upper.data();
  qp.blower = p.lower.data();
  qp.sense = nullptr;  // every constraint an ordinary inequality
  qp.break_points = nullptr;
  qp.nh = 0;
  qp.problem_type = 0;
  return qp;
}
}  // namespace

Solver::Solver(std::vector<Shape> shapes, std::vector<Problem> problems, double primal_tol) : impl_(new Impl) {
  Impl& d = *impl_;
  d.shapes = std::move(shapes);
  d.problems = std::move(problems);
  daqp_default_settings(&d.settings);
  if (primal_tol > 0) d.settings.primal_tol = primal_tol;
  const size_t P = d.problems.size(), S = d.shapes.size();
  d.xw.resize(P);
  d.xq.resize(P);
  d.lam.resize(P);
  d.flag_w.assign(P, 0);
  d.flag_q.assign(P, 0);
  d.iter_w.assign(P, 0);
  for (size_t i = 0; i < P; ++i) {
    const Shape& s = d.shapes[size_t(d.problems[i].shape)];
    d.xw[i].assign(size_t(s.n), 0.0);
    d.xq[i].assign(size_t(s.n), 0.0);
    d.lam[i].assign(size_t(s.n + s.rows), 0.0);
  }
  // Each shape set up on the first problem of it (a shape no problem has is left out).
  d.qp.resize(S);
  d.work.resize(S);
  for (size_t s = 0; s < S; ++s) {
    d.work[s] = DAQPWorkspace{};
    d.work[s].settings = nullptr;
    for (size_t i = 0; i < P; ++i)
      if (size_t(d.problems[i].shape) == s) {
        d.qp[s] = problem_of(d.shapes[s], d.problems[i]);
        d.work[s].settings = &d.settings;
        if (setup_daqp(&d.qp[s], &d.work[s], nullptr) < 0) std::abort();
        break;
      }
  }
}

Solver::~Solver() {
  Impl& d = *impl_;
  for (DAQPWorkspace& w : d.work)
    if (w.settings) {
      w.settings = nullptr;  // ours, not the workspace's
      free_daqp_workspace(&w);
      free_daqp_ldp(&w);
    }
}

void Solver::solve_warm() {
  Impl& d = *impl_;
  for (size_t i = 0; i < d.problems.size(); ++i) {
    Problem& p = d.problems[i];
    DAQPProblem& qp = d.qp[size_t(p.shape)];
    DAQPWorkspace& w = d.work[size_t(p.shape)];
    qp.f = p.f.data();
    qp.bupper = p.upper.data();
    qp.blower = p.lower.data();
    DAQPResult res{};
    res.x = d.xw[i].data();
    res.lam = d.lam[i].data();
    res.exitflag = daqp_update_ldp(DAQP_UPDATE_v | DAQP_UPDATE_d, &w, &qp);
    if (res.exitflag >= 0) daqp_solve(&res, &w);
    d.flag_w[i] = res.exitflag;
    d.iter_w[i] = res.iter;
  }
}

void Solver::solve_quadprog() {
  Impl& d = *impl_;
  for (size_t i = 0; i < d.problems.size(); ++i) {
    Problem& p = d.problems[i];
    DAQPProblem qp = problem_of(d.shapes[size_t(p.shape)], p);
    DAQPResult res{};
    res.x = d.xq[i].data();
    res.lam = d.lam[i].data();
    daqp_quadprog(&res, &qp, &d.settings);
    d.flag_q[i] = res.exitflag;
  }
}

const std::vector<double>& Solver::x_warm(size_t i) const { return impl_->xw[i]; }
const std::vector<double>& Solver::x_quadprog(size_t i) const { return impl_->xq[i]; }
int Solver::not_optimal_warm() const {
  int c = 0;
  for (int f : impl_->flag_w) c += f != DAQP_EXIT_OPTIMAL;
  return c;
}
int Solver::not_optimal_quadprog() const {
  int c = 0;
  for (int f : impl_->flag_q) c += f != DAQP_EXIT_OPTIMAL;
  return c;
}
double Solver::iterations_mean() const {
  double s = 0;
  for (int v : impl_->iter_w) s += v;
  return impl_->iter_w.empty() ? 0.0 : s / double(impl_->iter_w.size());
}
int Solver::iterations_max() const {
  int m = 0;
  for (int v : impl_->iter_w) m = v > m ? v : m;
  return m;
}

}  // namespace daqp_bench
