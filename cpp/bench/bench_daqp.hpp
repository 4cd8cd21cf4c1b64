// The DAQP side of ipilc_bench's sample-QP comparison (bench_daqp.cpp, linked only when CMake
// obtained DAQP's C sources: IPILC_BENCH_DAQP_VERSION is then defined). Plain data in and out, so
// that bench.cpp needs none of DAQP's headers.
#pragma once

#include <memory>
#include <vector>

namespace daqp_bench {

// The parts of a QP that a horizon length fixes: min 0.5 x'Hx + f'x subject to lower_i <= x_i <=
// upper_i (i < n, DAQP's simple bounds) and lower_{n+r} <= A_r x <= upper_{n+r} (rows r of A).
struct Shape {
  int n = 0, rows = 0;
  std::vector<double> H;  // n x n, symmetric positive definite
  std::vector<double> A;  // rows x n, row-major
};

// One QP: its shape and what changes from QP to QP.
struct Problem {
  int shape = 0;
  std::vector<double> f, lower, upper;  // n, and n + rows
};

// DAQP set up once per shape (its factor of H and the rows A R^-1 formed then, as the core forms
// J = L^-T once per horizon length), then each QP solved on it with only f and the bounds updated
// (daqp_update_ldp, daqp_solve); DAQP keeps the working set of the previous QP solved on that
// workspace as its starting point. Beside it, the one-shot daqp_quadprog (setup, solve, free).
// DAQP's default settings, but for primal_tol when it is given (> 0): the violation of a
// constraint that DAQP accepts at its solution (its default, 1e-6, lets x differ from the exact
// solution by about as much).
class Solver {
 public:
  Solver(std::vector<Shape> shapes, std::vector<Problem> problems, double primal_tol = 0);
  ~Solver();
  Solver(const Solver&) = delete;
  Solver& operator=(const Solver&) = delete;

  void solve_warm();      // every problem in order, on its shape's workspace
  void solve_quadprog();  // every problem in order, daqp_quadprog each

  // Of the last solve_warm() and solve_quadprog(): the solutions, and the problems whose exit flag
  // was not DAQP_EXIT_OPTIMAL (1).
  const std::vector<double>& x_warm(size_t i) const;
  const std::vector<double>& x_quadprog(size_t i) const;
  int not_optimal_warm() const;
  int not_optimal_quadprog() const;
  double iterations_mean() const;  // of the last solve_warm()
  int iterations_max() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace daqp_bench
