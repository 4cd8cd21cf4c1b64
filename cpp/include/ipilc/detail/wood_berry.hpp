// The Wood-Berry distillation column (Wood & Berry 1973), the multivariable case (docs/mimo.md),
// defined once: firmware_sim, the Cortex-M4 image, ipilc_bench, the C++ tests and (through the
// bindings) pytest read it from here; WoodBerryLoop is its run at fixed sizes.
// Minutes; y1 the top composition, y2 the bottom one; u1 the reflux, u2 the steam flow. Channel
// G_ji = K e^{-theta s} / (tau s + 1), sampled at dt = 1 min with a zero-order hold and the dead
// time an exact number of samples: K (1 - p) q^{-1-theta} / (1 - p q^{-1}), p = exp(-dt / tau).
#pragma once

#include <cmath>

#include "ipilc/batch.hpp"
#include "ipilc/controller.hpp"
#include "ipilc/model.hpp"
#include "ipilc/plant.hpp"
#include "ipilc/reference.hpp"
#include "ipilc/run.hpp"
#include "ipilc/settings.hpp"
#include "ipilc/task.hpp"

namespace ipilc {

struct WoodBerry {
  // Row j (output), column i (input).
  static constexpr double gain[2][2] = {{12.8, -18.9}, {6.6, -19.4}};
  static constexpr double tau[2][2] = {{16.7, 21.0}, {10.9, 14.4}};
  static constexpr int dead[2][2] = {{1, 3}, {7, 3}};
  static constexpr double dt = 1.0;
  static constexpr int T = 60;
  // The critical points, ordered by time then output: a set-point change of both compositions,
  // y1 to +1 and y2 to -1, at t = 20 (about a time constant), 40 and 60 (held to the batch's end).
  static constexpr int s = 6;
  static constexpr int times[s] = {20, 20, 40, 40, 60, 60};
  static constexpr int outputs[s] = {0, 1, 0, 1, 0, 1};
  static constexpr double values[s] = {1.0, -1.0, 1.0, -1.0, 1.0, -1.0};
  // The tuning of the named case (docs/mimo.md): N = 15 >= M + the steam's 3 samples of dead time
  // (the rank rule), M = 3, Q = I, S = I, the updating reference.
  static constexpr int N = 15, M = 3;
  static constexpr double Q = 1.0, S = 1.0, lambda0 = -0.8;
  // The exact column written over one denominator per output row: A diagonal of order 2 (each row
  // the product of its two channels' poles), B of order 1 + the longest dead time + 1 = 9.
  static constexpr int n = 2, m = 9;
  // The controller's model (docs/mimo.md): one time constant per output row, that of its diagonal
  // channel (16.7 and 14.4 min), every channel's gain and dead time kept; n = 1, m = 8.
  static constexpr int n1 = 1, m1 = 8;
  // The input bounds of the research code: each input within 5 % of its steady value for the set
  // point (wood_berry_box).
  static constexpr double box = 0.05;
};

// The steady inputs u_ss of the set point (values[0], values[1]) = (1, -1): G(0) u_ss = y_ss, G(0)
// the channels' gains (Cramer's rule): u_ss = (0.3099, 0.1570).
inline void wood_berry_steady(double u_ss[2]) {
  const auto& g = WoodBerry::gain;
  const double y0 = WoodBerry::values[0], y1 = WoodBerry::values[1], det = g[0][0] * g[1][1] - g[0][1] * g[1][0];
  u_ss[0] = (g[1][1] * y0 - g[0][1] * y1) / det;
  u_ss[1] = (g[0][0] * y1 - g[1][0] * y0) / det;
}

// The research code's box, u_ss,i -+ WoodBerry::box |u_ss,i| for every input i at every sample: u1 in
// [0.2944, 0.3254], u2 in [0.1491, 0.1648].
template <class Scalar>
void wood_berry_box(Scalar lo[2], Scalar hi[2]) {
  double u_ss[2];
  wood_berry_steady(u_ss);
  for (int i = 0; i < 2; ++i) {
    lo[i] = Scalar(u_ss[i] - WoodBerry::box * std::fabs(u_ss[i]));
    hi[i] = Scalar(u_ss[i] + WoodBerry::box * std::fabs(u_ss[i]));
  }
}

// The pole of channel (j, i) at dt.
inline double wood_berry_pole(int j, int i) { return std::exp(-WoodBerry::dt / WoodBerry::tau[j][i]); }

// The exact column, each output row over the product of its channels' denominators:
// A_j = (1 - p_j0 q^-1)(1 - p_j1 q^-1), B_ji = K_ji (1 - p_ji) q^{-1-theta_ji} (1 - p_jk q^-1), k != i.
// gains: each channel's gain multiplied by it, delays: added to each channel's dead time (a plant
// of the robustness study; null: the nominal column).
template <class Scalar, int n = Dynamic, int m = Dynamic, int ny = Dynamic, int nu = Dynamic>
Carima<Scalar, n, m, ny, nu> wood_berry_model(const double (*gains)[2] = nullptr, const int (*delays)[2] = nullptr) {
  int dead[2][2];
  int mm = 0;
  for (int j = 0; j < 2; ++j)
    for (int i = 0; i < 2; ++i) {
      dead[j][i] = WoodBerry::dead[j][i] + (delays ? delays[j][i] : 0);
      mm = dead[j][i] + 2 > mm ? dead[j][i] + 2 : mm;
    }
  if (m != Dynamic) mm = m;  // a fixed order: the nominal column's 9
  Carima<Scalar, n, m, ny, nu> model;
  model.a.setZero(2 * 2, 2);
  model.b.setZero(mm * 2, 2);
  for (int j = 0; j < 2; ++j) {
    const double p0 = wood_berry_pole(j, 0), p1 = wood_berry_pole(j, 1);
    model.a(0 * 2 + j, j) = Scalar(-(p0 + p1));
    model.a(1 * 2 + j, j) = Scalar(p0 * p1);
    for (int i = 0; i < 2; ++i) {
      const double g = WoodBerry::gain[j][i] * (gains ? gains[j][i] : 1.0) * (1.0 - wood_berry_pole(j, i));
      const double other = wood_berry_pole(j, 1 - i);  // the other channel's pole, in this row's numerator
      const int lag = 1 + dead[j][i];                  // B_lag holds the first coefficient
      model.b((lag - 1) * 2 + j, i) = Scalar(g);
      model.b(lag * 2 + j, i) = Scalar(-g * other);
    }
  }
  return model;
}

// The controller's model of the named case: row j over (1 - p_jj q^-1) alone, channel (j, i) as
// K_ji (1 - p_jj) q^{-1-theta_ji} / (1 - p_jj q^-1): the same gains and dead times, one time
// constant per output.
template <class Scalar, int n = Dynamic, int m = Dynamic, int ny = Dynamic, int nu = Dynamic>
Carima<Scalar, n, m, ny, nu> wood_berry_first_order() {
  Carima<Scalar, n, m, ny, nu> model;
  model.a.setZero(2, 2);
  model.b.setZero(WoodBerry::m1 * 2, 2);
  for (int j = 0; j < 2; ++j) {
    const double p = wood_berry_pole(j, j);
    model.a(j, j) = Scalar(-p);
    for (int i = 0; i < 2; ++i) model.b(WoodBerry::dead[j][i] * 2 + j, i) = Scalar(WoodBerry::gain[j][i] * (1.0 - p));
  }
  return model;
}

// The named case's task; it views WoodBerry's arrays and `values` (s entries), converted here.
template <class Scalar>
Task<Scalar> wood_berry_task(Scalar* values) {
  for (int i = 0; i < WoodBerry::s; ++i) values[i] = Scalar(WoodBerry::values[i]);
  return Task<Scalar>{WoodBerry::times, values, WoodBerry::s, WoodBerry::T, WoodBerry::outputs, 2};
}

// The named case run the one way, at fixed sizes in Scalar: the controller's model (first order per
// row, n1 = 1, m1 = 8) against the exact column as the plant (n = 2, m = 9), Q = WB::Q I, S = WB::S I,
// r(.,1) the smooth initial reference; the batch memory and the targets are members. No heap, no
// exceptions, no iostream: firmware_sim, the Cortex-M4 image and ipilc_bench use it. The controller
// views this object's memory, so it is neither copied nor moved. Limiter: QpLimiter for input
// bounds (box(): the research code's).
template <class Scalar, template <class, int, int, int, int, int, int> class Limiter = NoLimiter>
class WoodBerryLoop {
 public:
  using WB = WoodBerry;
  static constexpr int ny = 2, nu = 2, T = WB::T;
  using Ctl = Controller<Scalar, WB::n1, WB::m1, WB::N, WB::M, Limiter, ny, nu>;
  using Plant = CarimaPlant<Scalar, WB::n, WB::m, ny, nu>;

  Ctl ctl;      // not ready until setup() returns ok
  Plant plant;  // the exact column, at rest

  WoodBerryLoop() : plant(wood_berry_model<Scalar, WB::n, WB::m, ny, nu>()) {}

  static typename Ctl::Model model() { return wood_berry_first_order<Scalar, WB::n1, WB::m1, ny, nu>(); }
  static typename Ctl::TuningT tuning() {
    typename Ctl::TuningT tuning;
    tuning.Q = Scalar(WB::Q) * Ctl::TuningT::Sz::MatQ::Identity();
    tuning.S = Scalar(WB::S) * Ctl::TuningT::Sz::MatS::Identity();
    return tuning;
  }
  // The named case's settings: the paper's defaults with WB::lambda0.
  static Settings<Scalar> settings() {
    Settings<Scalar> s;
    s.lambda0 = Scalar(WB::lambda0);
    return s;
  }
  // This object's batch memory: y(0..T), u(0..T-1), r(0..T), two values each, time-major.
  Batch<Scalar> batch_memory() { return Batch<Scalar>(y_, u_, r_, T, Channels{ny, nu}); }

  // The research code's bounds (wood_berry_box), one value per input, viewing this object's memory.
  const Constraints<Scalar>* box() {
    wood_berry_box(lo_, hi_);
    box_ = Constraints<Scalar>{{lo_, nu}, {hi_, nu}, {}, {}};
    return &box_;
  }

  // r(.,1) into batch.r, then Controller::setup (which zeros y and u: iteration 0 at rest) on that
  // memory (T samples, 2 outputs, 2 inputs; by default this object's own), with the input bounds
  // (viewed: they must outlive the controller; null: none).
  Status setup(const Settings<Scalar>& settings = {}, const Constraints<Scalar>* bounds = nullptr) {
    return setup(batch_memory(), settings, bounds);
  }
  Status setup(Batch<Scalar> batch, const Settings<Scalar>& settings = {},
               const Constraints<Scalar>* bounds = nullptr) {
    const Task<Scalar> task = wood_berry_task<Scalar>(values_);  // viewed by the controller
    initial_reference(InitialReference::smooth, task, batch.r);
    return ctl.setup(model(), tuning(), task, batch, settings, bounds);
  }

  // Batches k = 1..iterations against the plant, recorded: ipilc::run.
  Status run(Index iterations, const Record<Scalar>& record) { return ipilc::run(ctl, plant, iterations, record); }

  // One batch against the plant from rest: begin_batch, then for t = 0..T-1 the plant's outputs y
  // and step(t, y, u), which must make the controller's step (ctl.step(y, u); a firmware may time
  // it), u into the plant; end_batch on y(T). Returns E_p of the batch. The same arithmetic as run().
  template <class Step>
  Scalar batch(Step&& step) {
    Scalar y[ny], u[nu];
    ctl.begin_batch();
    plant.reset();
    for (Index t = 0; t < T; ++t) {
      plant.output(nullptr, y);
      step(t, static_cast<const Scalar*>(y), u);
      plant.input(u);
    }
    plant.output(nullptr, y);
    return ctl.end_batch(y);
  }

 private:
  WoodBerryLoop(const WoodBerryLoop&);  // not copied (nor moved): declared, never defined
  WoodBerryLoop& operator=(const WoodBerryLoop&);
  Scalar values_[WB::s];
  Scalar y_[(T + 1) * ny] = {}, u_[T * nu] = {}, r_[(T + 1) * ny] = {};
  Scalar lo_[nu] = {}, hi_[nu] = {};  // box()
  Constraints<Scalar> box_{};
};

}  // namespace ipilc
