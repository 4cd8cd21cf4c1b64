// The paper's two systems (section 4, conventions §6), defined once: firmware_sim, the C++ tests
// and (through the bindings) pytest all read them from here.
#pragma once

#include "ipilc/gains.hpp"
#include "ipilc/task.hpp"

namespace ipilc {

struct PaperCase {
  const char* name;
  double a[2];       // A = 1 + a1 q^-1 + a2 q^-2
  double b[2];       // B = b1 q^-1 + b2 q^-2
  int times[4];      // critical times t_i
  double values[4];  // targets y_r(t_i)
  int T;
  int N, M;
  double Q, S;  // multiples of the identity
  double lambda0;
};

inline constexpr PaperCase paper_cases[2] = {
    {"unstable", {2.0, 2.0}, {1.0, 0.5}, {10, 19, 22, 37}, {3.0, 5.7, 6.6, 11.1}, 100, 4, 3, 5.0, 1.0, -0.8},
    {"stable", {-1.5, 0.7}, {1.0, 0.5}, {32, 40, 65, 92}, {6.0, 8.0, -5.0, 9.0}, 100, 4, 3, 5.0, 1.0, -0.8},
};

// A case's model and tuning (Q = Q I, S = S I) in any instantiation, fixed <2,2>, <4,3> or Dynamic.
template <class Scalar, int n = Dynamic, int m = Dynamic>
Carima<Scalar, n, m> model_of(const PaperCase& pc) {
  Carima<Scalar, n, m> model;
  model.a.resize(2);
  model.b.resize(2);
  model.a << Scalar(pc.a[0]), Scalar(pc.a[1]);
  model.b << Scalar(pc.b[0]), Scalar(pc.b[1]);
  return model;
}

template <class Scalar, int N = Dynamic, int M = Dynamic>
Tuning<Scalar, N, M> tuning_of(const PaperCase& pc) {
  Tuning<Scalar, N, M> tuning;
  tuning.Q = Scalar(pc.Q) * Tuning<Scalar, N, M>::Sz::MatQ::Identity(pc.N, pc.N);
  tuning.S = Scalar(pc.S) * Tuning<Scalar, N, M>::Sz::MatS::Identity(pc.M, pc.M);
  return tuning;
}

// A case's task; its targets are converted into `values` (4 entries), which it views.
template <class Scalar>
Task<Scalar> task_of(const PaperCase& pc, Scalar* values) {
  for (int i = 0; i < 4; ++i) values[i] = Scalar(pc.values[i]);
  return Task<Scalar>{pc.times, values, 4, pc.T};
}

}  // namespace ipilc
