// firmware_sim's host side: a case description, eq. (27) with its own seeded generator, a sensor
// that fails at given samples, and one simulation that allocates at construction only and then
// runs ipilc::run. Used by main.cpp and by tests/cpp/test_embedded.cpp.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <random>
#include <vector>

#include "ipilc.hpp"
#include "ipilc/detail/paper_cases.hpp"

namespace fwsim {

using ipilc::Index;

// One case, in double, whatever the precision it is run in.
struct Spec {
  std::vector<double> a, b;    // A = 1 + a1 q^-1 + .., B = b1 q^-1 + .. (conventions §1)
  std::vector<int> times;      // critical times t_i
  std::vector<double> values;  // targets y_r(t_i)
  int T = 0;
  int N = ipilc::Defaults::N, M = ipilc::Defaults::M;
  double Q = ipilc::Defaults::Q, S = ipilc::Defaults::S;  // multiples of the identity
  double gamma = ipilc::Defaults::gamma;                  // learning gain
  ipilc::Settings<double> settings;                       // reference, lambda0, divergence (start: rest)
  ipilc::InitialReference initial = ipilc::InitialReference::smooth;
  int iterations = 30;
  bool eq27 = false;               // disturbance eq. (27), else w = 0
  std::uint64_t seed = 1;          // of eq. (27)'s generator
  std::vector<int> fault_samples;  // samples t of iteration fault_iteration whose measurement fails
  int fault_iteration = 0;         // 0: no fault
  double fault_value = std::numeric_limits<double>::quiet_NaN();
  int abort_iteration = 0;               // 0: none; else batch k is interrupted after abort_sample steps,
  int abort_sample = 0;                  // undone (Controller::abort_batch) and run again
  std::vector<double> plant_a, plant_b;  // the simulated plant, if not the model (model mismatch)
  bool adapt = false;                    // adaptive IPILC (ipilc::Adaptive): RLS between batches
  double forgetting = ipilc::Defaults::forgetting;
  double initial_covariance = ipilc::Defaults::initial_covariance;
  // Actuator limits of the constrained step (conventions §10), one value for every sample, each
  // optional: any given runs the QpLimiter instantiation with ipilc::Constraints. Output limits
  // (soft, §10) at t = 1..T: the QpOutputLimiter instantiation.
  std::optional<double> u_min, u_max, du_max, v_max, y_min, y_max;

  bool outputs() const { return y_min || y_max; }
  bool bounded() const { return u_min || u_max || du_max || v_max || outputs(); }
};

// A paper case (detail/paper_cases.hpp); fixed = true runs it with the fixed reference.
inline Spec paper_spec(const ipilc::PaperCase& pc, bool fixed, bool disturbed) {
  Spec s;
  s.a.assign(pc.a, pc.a + 2);
  s.b.assign(pc.b, pc.b + 2);
  s.times.assign(pc.times, pc.times + 4);
  s.values.assign(pc.values, pc.values + 4);
  s.T = pc.T;
  s.N = pc.N;
  s.M = pc.M;
  s.Q = pc.Q;
  s.S = pc.S;
  s.settings.reference = fixed ? ipilc::ReferenceMode::fixed : ipilc::ReferenceMode::updating;
  s.settings.lambda0 = pc.lambda0;
  s.eq27 = disturbed;
  return s;
}

// Eq. (27) taken literally (conventions §7): w(t,k) = 3e12 sin(ceil(8 rand(k)) pi t), one uniform
// draw per iteration from std::mt19937_64 (its output sequence is fixed by the standard; the
// uniform is formed from its bits here, not by a library-specific distribution).
class Eq27 {
 public:
  explicit Eq27(std::uint64_t seed) : gen_(seed) {}

  // ceil(8 rand) with rand uniform in (0, 1]: j in 1..8.
  int draw() {
    const double u = double((gen_() >> 11) + 1) * 0x1p-53;
    return int(std::ceil(8.0 * u));
  }

  // In double throughout (EIGEN_PI is a long double): the rounding of j pi t is what w is made of.
  static double w(int j, Index t) {
    const double pi = 3.141592653589793;
    return 3e12 * std::sin(double(j) * pi * double(t));
  }

 private:
  std::mt19937_64 gen_;
};

// A sensor in front of a plant: at the listed samples of one iteration the measurement is `value`
// (NaN or inf) while the plant itself runs on. Counts iterations by its reset() calls.
template <class Plant, class Scalar>
class FaultySensor {
 public:
  FaultySensor(Plant& plant, const int* samples, Index count, Index iteration, Scalar value)
      : plant_(plant), samples_(samples), count_(count), iteration_(iteration), value_(value) {}

  void reset() {
    plant_.reset();
    t_ = 0;
    ++k_;
  }

  Scalar output(Scalar w) {
    const Scalar y = plant_.output(w);
    bool fault = false;
    for (Index i = 0; i < count_; ++i) fault = fault || (k_ == iteration_ && samples_[i] == t_);
    ++t_;
    return fault ? value_ : y;
  }

  void input(Scalar u) { plant_.input(u); }

 private:
  Plant& plant_;
  const int* samples_;
  Index count_, iteration_;
  Scalar value_;
  Index t_ = 0, k_ = 0;
};

// One run of a Spec: the constructor sets everything up (the core's Controller::setup checks it)
// and allocates; run() allocates nothing. Limiter: ipilc::QpLimiter for the Spec's actuator
// limits (with ipilc::NoLimiter, a Spec with limits is the core's Status::unbounded).
template <class Scalar, int n, int m, int N, int M,
          template <class, int, int, int, int, int, int> class Limiter = ipilc::NoLimiter>
class Simulation {
 public:
  using Model = ipilc::Carima<Scalar, n, m>;
  using TuningT = ipilc::Tuning<Scalar, N, M>;
  using Plant = ipilc::CarimaPlant<Scalar, n, m>;
  // It views its own members (batch memory, times): a copy would point into the original.
  Simulation(const Simulation&) = delete;
  Simulation& operator=(const Simulation&) = delete;

  // record: keep y, u, r of every iteration (else errors and faults only).
  Simulation(const Spec& spec, bool record)
      : spec_(spec),
        model_(make_model(spec)),
        T_(spec.T >= 1 ? spec.T : 1),  // sizes stay valid when the spec is refused
        K_(spec.iterations >= 1 ? spec.iterations : 1),
        keep_(record ? K_ : 0),
        y_(T_ + 1),
        u_(T_),
        r_(T_ + 1),
        undo_(spec.abort_iteration ? 3 * T_ + 2 : 0),
        values_(spec.values.begin(), spec.values.end()),
        errors_(K_),
        faults_(K_),
        relaxed_(K_),
        predicted_(K_),
        measured_(K_),
        verdicts_(K_, ipilc::Status::ok),
        Y_(keep_ * (T_ + 1)),
        U_(keep_ * T_),
        R_(keep_ * (T_ + 1)),
        w_(spec.eq27 ? K_ * (T_ + 1) : 0),
        plant_(make_model(spec, true)),
        sensor_(plant_, spec_.fault_samples.data(), Index(spec_.fault_samples.size()), spec.fault_iteration,
                Scalar(spec.fault_value)) {
    status_ = setup();
    if (status_ != ipilc::Status::ok) return;
    if (spec.eq27) {  // the draws for every iteration, before the run (host side)
      Eq27 gen(spec.seed);
      for (Index k = 0; k < K_; ++k) {
        const int j = gen.draw();
        for (Index t = 0; t <= T_; ++t) w_[k * (T_ + 1) + t] = Scalar(Eq27::w(j, t));
      }
    }
  }

  ipilc::Status status() const { return status_; }

  // Iterations 1..K from the initial reference: ipilc::run through the sensor. With an abort, batch
  // k starts, runs abort_sample steps on the plant, is undone, and then runs again with the rest.
  void run() {
    const Index ka = spec_.abort_iteration;
    if (ka == 0) return run_part(0, K_);
    run_part(0, ka - 1);
    ctl_.begin_batch();
    plant_.reset();  // not through the sensor: its faults count whole batches
    const Scalar* wk = spec_.eq27 ? w_.data() + (ka - 1) * (T_ + 1) : nullptr;
    for (Index t = 0; t < spec_.abort_sample; ++t) plant_.input(ctl_.step(plant_.output(wk ? wk[t] : Scalar(0))));
    ctl_.abort_batch();
    run_part(ka - 1, K_ - ka + 1);
  }

  Index T() const { return T_; }
  Index iterations() const { return K_; }
  Index kept() const { return keep_; }
  const std::vector<Scalar>& errors() const { return errors_; }
  const std::vector<Index>& faults() const { return faults_; }
  // Per iteration: the samples whose bounds were relaxed (Controller::relaxed; 0 without limits).
  const std::vector<Index>& relaxed() const { return relaxed_; }
  // Per iteration (Controller::predicted, measured; 0 without output limits): the samples whose output
  // limits could not hold on the prediction, and the outputs measured past them.
  const std::vector<Index>& predicted() const { return predicted_; }
  const std::vector<Index>& measured() const { return measured_; }
  const std::vector<ipilc::Status>& verdicts() const { return verdicts_; }  // batch_status() after each batch
  // Row k-1 (iteration k), row-major: y, r (T+1 values), u (T values), w (T+1 values, if eq. 27).
  const std::vector<Scalar>& y() const { return Y_; }
  const std::vector<Scalar>& u() const { return U_; }
  const std::vector<Scalar>& r() const { return R_; }
  const std::vector<Scalar>& w() const { return w_; }
  const Model& model() const { return ctl_.model(); }  // the model of the next batch (adapted)
  Index unexcited() const { return ctl_.unexcited(); }
  Index diverged_at() const { return diverged_at_; }  // the first iteration judged diverging (batch_status), or 0
  Index rejected() const { return ctl_.rejected(); }

 private:
  // Iterations first+1..first+count into their rows of the record.
  void run_part(Index first, Index count) {
    const auto at = [&](auto& v, Index width) { return keep_ ? v.data() + first * width : v.data(); };
    Index diverged = 0;
    ipilc::Record<Scalar> rec{errors_.data() + first, faults_.data() + first, at(Y_, T_ + 1), at(U_, T_),
                              at(R_, T_ + 1),         keep_ ? count : 0,      nullptr,        &diverged};
    rec.relaxed = relaxed_.data() + first;
    rec.predicted = predicted_.data() + first;
    rec.measured = measured_.data() + first;
    rec.verdicts = verdicts_.data() + first;
    ipilc::RunOptions<Scalar> options;
    if (spec_.eq27) options.disturbance = w_.data() + first * (T_ + 1);
    ipilc::run(ctl_, sensor_, count, rec, options);
    if (diverged_at_ == 0 && diverged != 0) diverged_at_ = first + diverged;
  }

  // What only a Spec can get wrong (the sizes a fixed instantiation takes, a target per time), then
  // the core's one setup for all the rest.
  ipilc::Status setup() {
    const Spec& s = spec_;
    if (s.times.size() != s.values.size() || (n != ipilc::Dynamic && Index(s.a.size()) != n) ||
        (m != ipilc::Dynamic && Index(s.b.size()) != m) || (N != ipilc::Dynamic && s.N != N) ||
        (M != ipilc::Dynamic && s.M != M))
      return ipilc::Status::bad_size;
    if ((n != ipilc::Dynamic && !s.plant_a.empty() && Index(s.plant_a.size()) != n) ||
        (m != ipilc::Dynamic && !s.plant_b.empty() && Index(s.plant_b.size()) != m))
      return ipilc::Status::bad_size;
    const Model plant = make_model(s, true);  // a simulator: only its own rules
    if (plant.check() != ipilc::Status::ok) return plant.check();
    const ipilc::Task<Scalar> task{spec_.times.data(), values_.data(), Index(values_.size()), Index(s.T)};
    if (task.check() != ipilc::Status::ok) return task.check();  // before the reference is drawn from it
    // Q = Q I, S = S I; a horizon outside the core's bounds gives an empty matrix of that many rows
    // (nothing large is allocated), which Gains::check refuses with the core's message.
    const auto shaped = [](Index h, Index max) { return h >= 1 && h <= max; };
    TuningT tuning;
    if (shaped(s.N, ipilc::max_N))
      tuning.Q = Scalar(s.Q) * TuningT::Sz::MatQ::Identity(s.N, s.N);
    else
      tuning.Q.resize(s.N < 0 ? 0 : s.N, 0);
    if (shaped(s.M, ipilc::max_M) && s.M <= ipilc::max_N)
      tuning.S = Scalar(s.S) * TuningT::Sz::MatS::Identity(s.M, s.M);
    else
      tuning.S.resize(s.M < 0 ? 0 : s.M, 0);
    tuning.gamma = Scalar(s.gamma);
    ipilc::Batch<Scalar> batch(y_.data(), u_.data(), r_.data(), T_, undo_.empty() ? nullptr : undo_.data());
    ipilc::initial_reference(s.initial, task, batch.r);
    const ipilc::RlsSettings<Scalar> rls{Scalar(s.forgetting), Scalar(s.initial_covariance),
                                         Scalar(ipilc::Defaults::min_information)};
    // The limits, each one value for every sample (a Bound of size 1) viewing limits_, which
    // outlives the controller; their rules are the core's (Constraints::check against T), applied
    // to the values as given (in double: a float run must not accept a du_max of -1e-300 because
    // it rounds to -0) and again, by setup, as the controller holds them.
    const std::optional<double>* given[6] = {&s.u_min, &s.u_max, &s.du_max, &s.v_max, &s.y_min, &s.y_max};
    double as_given[6];
    ipilc::Constraints<double> check;
    ipilc::Bound<double>* checked[6] = {&check.u_min, &check.u_max, &check.du_max,
                                        &check.v_max, &check.y_min, &check.y_max};
    for (int i = 0; i < 6; ++i) {
      as_given[i] = *given[i] ? **given[i] : 0.0;
      *checked[i] = ipilc::Bound<double>{*given[i] ? &as_given[i] : nullptr, *given[i] ? 1 : 0};
    }
    if (check.check(Index(s.T)) != ipilc::Status::ok) return check.check(Index(s.T));
    ipilc::Bound<Scalar>* bounds[6] = {&constraints_.u_min, &constraints_.u_max, &constraints_.du_max,
                                       &constraints_.v_max, &constraints_.y_min, &constraints_.y_max};
    for (int i = 0; i < 6; ++i) {  // in float rounded inward, as Python's float32 (ipilc::bound_in)
      limits_[i] = *given[i] ? ipilc::bound_in<Scalar>(**given[i], i) : Scalar(0);
      *bounds[i] = ipilc::Bound<Scalar>{*given[i] ? &limits_[i] : nullptr, *given[i] ? 1 : 0};
    }
    const ipilc::Settings<Scalar> settings{
        s.settings.reference, Scalar(s.settings.lambda0),   ipilc::Start::rest,       Scalar(s.settings.divergence),
        s.settings.window,    Scalar(s.settings.tolerance), Scalar(s.settings.growth)};
    return ctl_.setup(model_, tuning, task, batch, settings, s.bounded() ? &constraints_ : nullptr,
                      s.adapt ? &rls : nullptr);
  }

  // The model, or (plant = true) the simulated plant: plant_a, plant_b where given.
  static Model make_model(const Spec& s, bool plant = false) {
    const std::vector<double>& a = plant && !s.plant_a.empty() ? s.plant_a : s.a;
    const std::vector<double>& b = plant && !s.plant_b.empty() ? s.plant_b : s.b;
    Model model;
    const Index na = n == ipilc::Dynamic ? Index(a.size()) : n, nb = m == ipilc::Dynamic ? Index(b.size()) : m;
    model.a.setZero(na);
    model.b.setZero(nb);
    for (Index i = 0; i < na && i < Index(a.size()); ++i) model.a[i] = Scalar(a[size_t(i)]);
    for (Index i = 0; i < nb && i < Index(b.size()); ++i) model.b[i] = Scalar(b[size_t(i)]);
    return model;
  }

  Spec spec_;
  ipilc::Status status_ = ipilc::Status::not_ready;
  Index diverged_at_ = 0;
  Model model_;
  Index T_, K_, keep_;
  std::vector<Scalar> y_, u_, r_, undo_, values_;
  std::vector<Scalar> errors_;
  std::vector<Index> faults_, relaxed_, predicted_, measured_;
  std::vector<ipilc::Status> verdicts_;
  std::vector<Scalar> Y_, U_, R_, w_;
  Scalar limits_[6] = {};  // u_min, u_max, du_max, v_max, y_min, y_max as given (constraints_ views them)
  ipilc::Constraints<Scalar> constraints_{};
  ipilc::Adaptive<Scalar, n, m, N, M, Limiter> ctl_;  // without --adapt, the Controller itself
  Plant plant_;
  FaultySensor<Plant, Scalar> sensor_;
};

}  // namespace fwsim
