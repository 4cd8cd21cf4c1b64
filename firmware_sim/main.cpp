// firmware_sim: the paper's cases, or any case given by flags, run by the header-only core alone.
// Named cases use the fixed-size instantiation <2, 2, 4, 3>; flag cases the dynamic one; with
// actuator limits (--u-min --u-max --du-max --v-max), the QpLimiter instantiation of either; with
// output limits (--y-min --y-max), the QpOutputLimiter one.
// No exceptions, no RTTI, no iostream: it builds with the embedded flags (IPILC_EMBEDDED).
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "mimo.hpp"
#include "sim.hpp"
#include "ipilc/detail/paper_cases.hpp"

namespace {

using fwsim::Index;
using fwsim::Spec;

const char* const usage_text =
    "usage: firmware_sim --case unstable|stable|stable-fixed|stable-disturbed|wood-berry [options]\n"
    "       firmware_sim --a A1,..,An --b B1,..,Bm --points T1:Y1,..,Ts:Ys --T T [case flags] [options]\n"
    "case flags (not with --case; defaults in brackets):\n"
    "  --N N [4]  --M M [3]  --Q Q [5]  --S S [1] (multiples of the identity)  --gamma G [1]\n"
    "  --lambda0 L [-0.8]  --reference updating|fixed [updating]  --disturbance none|eq27 [none]\n"
    "  --plant-a A1,..,An --plant-b B1,..,Bm (the simulated plant, if not the model)\n"
    "  --adapt none|rls [none] --forgetting F [1] --initial-covariance C [1e4] (adaptive IPILC; with\n"
    "  --case wood-berry too, every row of its model learnt)\n"
    "options:\n"
    "  --iterations K [30]  --float  --csv FILE  --initial-reference smooth|linear|zero [smooth]\n"
    "  --seed S [1] (eq. 27's generator)  --divergence F [1000] (the divergence guard's factor, > 1; inf: off)\n"
    "  --window W [10] --tolerance E [1e-6] --growth G [10] (the supervisor: W rising batches past G times\n"
    "  the best E_p, or W batches of still inputs, while E_p > E sum y_r^2; W = 0: off)\n"
    "  --fault-samples T1,..,Tj --fault-iteration K [--fault-value nan|inf|-inf [nan]]\n"
    "  --abort-at K:T (batch K stops after T steps, is undone by abort_batch() and runs again)\n"
    "  --u-min X --u-max X (u_min <= u <= u_max)  --du-max X (|u(t,k) - u(t-1,k)| <= du_max, u(-1,k) = 0)\n"
    "  --v-max X (|u(t,k) - u(t,k-1)| <= v_max): actuator limits, each optional, for every sample; the\n"
    "  constrained step (a QP per sample) keeps them, relaxing v_max, then du_max, where none meets all;\n"
    "  --case wood-berry: one value for both inputs or one per input (X1,X2), or --box (each input within\n"
    "  5 % of its steady value: the research code's bounds)\n"
    "  --y-min X --y-max X (y_min <= y(t,k) <= y_max, t = 1..T): output limits, soft: each sample's QP keeps\n"
    "  its predicted outputs inside them wherever the input bounds allow (an exact penalty); --case\n"
    "  wood-berry: one value for both outputs or one per output (X1,X2)\n"
    "  --plant-gain G11,G12,G21,G22 (--case wood-berry: the simulated column's channel gains K_ji times\n"
    "  G_ji, the controller's model left nominal) [1,1,1,1]\n"
    "  -h, --help\n"
    "output: one line per iteration on stdout, \"k E_p\" (%.17g); for each iteration with faults a\n"
    "line on stderr, one for each iteration with relaxed bounds, one for the first iteration the\n"
    "divergence guard or the supervisor's growth flags, one for the first it finds stalled, one for each iteration\n"
    "whose output limits broke (predicted: samples whose limits no input within its bounds could keep; measured:\n"
    "outputs measured past them); --csv FILE: a header and "
    "k,t,y,u,r,w for t = 0..T of every iteration\n"
    "(u: the input applied, inside the limits).\n"
    "exit status: 0 done, 2 bad flag or value.\n";

// What is wrong, then the usage, on stderr; exit status 2.
int bad(const std::string& what) {
  std::fprintf(stderr, "firmware_sim: %s\n%s", what.c_str(), usage_text);
  return 2;
}

// "--flag: expected <what>, got 'value'"
int bad_value(const char* flag, const char* what, const char* value) {
  return bad(std::string(flag) + ": expected " + what + ", got '" + value + "'");
}

bool parse_long(const char* s, long lo, long hi, long& out) {
  if (!s || !*s) return false;
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(s, &end, 10);
  if (errno != 0 || *end != '\0' || v < lo || v > hi) return false;
  out = v;
  return true;
}

bool parse_int(const char* s, long lo, long hi, int& out) {
  long v = 0;
  if (!parse_long(s, lo, hi, v)) return false;
  out = int(v);
  return true;
}

// A number as strtod reads it: nan, inf and an overflow (inf) included, an underflow the subnormal
// or zero it rounds to. Whether the value is allowed is the core's rule, not the parser's.
bool parse_double(const char* s, double& out) {
  if (!s || !*s) return false;
  char* end = nullptr;
  const double v = std::strtod(s, &end);
  if (*end != '\0') return false;
  out = v;
  return true;
}

// "x1,x2,..": each item parsed by `item` (false on any empty or bad item).
template <class Item>
bool parse_list(const char* s, Item item) {
  if (!s || !*s) return false;
  std::string all(s);
  size_t start = 0;
  for (;;) {
    const size_t comma = all.find(',', start);
    const std::string part = all.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    if (!item(part.c_str())) return false;
    if (comma == std::string::npos) return true;
    start = comma + 1;
  }
}

bool parse_doubles(const char* s, std::vector<double>& out) {
  out.clear();
  return parse_list(s, [&](const char* p) {
    double v = 0;
    if (!parse_double(p, v)) return false;
    out.push_back(v);
    return true;
  });
}

bool parse_ints(const char* s, std::vector<int>& out) {
  out.clear();
  return parse_list(s, [&](const char* p) {
    int v = 0;
    if (!parse_int(p, 0, std::numeric_limits<int>::max(), v)) return false;
    out.push_back(v);
    return true;
  });
}

bool parse_points(const char* s, std::vector<int>& times, std::vector<double>& values) {
  times.clear();
  values.clear();
  return parse_list(s, [&](const char* p) {
    const char* colon = std::strchr(p, ':');
    if (!colon) return false;
    const std::string t(p, size_t(colon - p));
    int ti = 0;
    double yi = 0;
    if (!parse_int(t.c_str(), std::numeric_limits<int>::min(), std::numeric_limits<int>::max(), ti) ||
        !parse_double(colon + 1, yi))
      return false;
    times.push_back(ti);
    values.push_back(yi);
    return true;
  });
}

// Iteration k's lines on stderr from its counts (Controller::faults, relaxed, predicted, measured).
void report(Index k, Index faults, Index relaxed, Index predicted, Index measured) {
  if (faults > 0)
    std::fprintf(stderr, "firmware_sim: iteration %d: %d fault(s): non-finite measurement or input, u(t,k-1) kept\n",
                 int(k), int(faults));
  if (relaxed > 0)  // Controller::relaxed: no input met every bound there
    std::fprintf(stderr,
                 "firmware_sim: iteration %d: %d sample(s) with relaxed bounds: no input met them all "
                 "(v_max relaxed first, then du_max)\n",
                 int(k), int(relaxed));
  if (predicted > 0 || measured > 0)
    std::fprintf(stderr,
                 "firmware_sim: iteration %d: output limits broken: %d sample(s) predicted past them (no input "
                 "within its bounds kept them), %d output(s) measured past them\n",
                 int(k), int(predicted), int(measured));
}

template <class Scalar, int n, int m, int N, int M, template <class, int, int, int, int, int, int> class Limiter>
int execute(const Spec& spec, const char* csv_path) {
  const bool csv = csv_path != nullptr;
  fwsim::Simulation<Scalar, n, m, N, M, Limiter> sim(spec, csv);
  if (sim.status() != ipilc::Status::ok) return bad(ipilc::message(sim.status()));  // the core's words
  std::FILE* f = nullptr;
  if (csv) {
    f = std::fopen(csv_path, "w");
    if (!f) return bad(std::string("--csv: cannot open ") + csv_path + " for writing: " + std::strerror(errno));
  }
  sim.run();
  const Index T = sim.T();
  if (spec.abort_iteration)
    std::fprintf(stderr, "firmware_sim: iteration %d: aborted after %d step(s), undone, run again\n",
                 spec.abort_iteration, spec.abort_sample);
  if (spec.adapt) {  // the model the next batch would use, and what the estimator refused
    std::fprintf(stderr, "firmware_sim: adapted model a =");
    for (Index i = 0; i < sim.model().a.size(); ++i) std::fprintf(stderr, " %.17g", double(sim.model().a[i]));
    std::fprintf(stderr, ", b =");
    for (Index i = 0; i < sim.model().b.size(); ++i) std::fprintf(stderr, " %.17g", double(sim.model().b[i]));
    std::fprintf(stderr, "; %d batch(es) without excitation, %d estimate(s) rejected\n", int(sim.unexcited()),
                 int(sim.rejected()));
  }
  for (Index k = 0; k < sim.iterations(); ++k) {
    const size_t i = size_t(k);
    std::printf("%d %.17g\n", int(k + 1), double(sim.errors()[i]));
    report(k + 1, sim.faults()[i], sim.relaxed()[i], sim.predicted()[i], sim.measured()[i]);
  }
  // The core's divergence guard and supervisor (Controller::batch_status): the first batch that
  // diverged or rose, and the first that stalled, once each.
  bool grew = false, stalled = false;
  for (Index k = 0; k < sim.iterations(); ++k) {
    const ipilc::Status v = sim.verdicts()[size_t(k)];
    bool& seen = v == ipilc::Status::stalled ? stalled : grew;
    if (v != ipilc::Status::ok && !seen) {
      seen = true;
      std::fprintf(stderr, "firmware_sim: iteration %d: %s\n", int(k + 1), ipilc::message(v));
    }
  }
  if (csv) {
    // y: the outputs the controller kept (at a failed measurement, y(t,k-1)); r: the reference used
    // in iteration k; u(T) does not exist (conventions §1) and is written as nan; w: the disturbance.
    std::fprintf(f, "k,t,y,u,r,w\n");
    for (Index k = 0; k < sim.kept(); ++k) {
      for (Index t = 0; t <= T; ++t) {
        const size_t i = size_t(k * (T + 1) + t);
        const double u = t < T ? double(sim.u()[size_t(k * T + t)]) : std::nan("");
        const double w = sim.w().empty() ? 0.0 : double(sim.w()[i]);
        std::fprintf(f, "%d,%d,%.17g,%.17g,%.17g,%.17g\n", int(k + 1), int(t), double(sim.y()[i]), u,
                     double(sim.r()[i]), w);
      }
    }
    if (std::fclose(f) != 0) return bad(std::string("--csv: cannot write ") + csv_path);
  }
  std::fflush(stdout);
  return 0;
}

// What the command line says, beside the case itself.
struct Options {
  Spec spec;
  const char* name = nullptr;  // --case
  const char* csv = nullptr;
  bool use_float = false, fixed = false, have_fault_samples = false, have_fault_iteration = false;
  bool have_lambda0 = false;
  bool adapt_flags = false, have_plant_gain = false;  // --adapt --forgetting --initial-covariance; --plant-gain
  double plant_gain[4] = {1.0, 1.0, 1.0, 1.0};        // row-major: (y1, u1), (y1, u2), (y2, u1), (y2, u2)
  // The bounds per input of --case wood-berry (kind u_min, u_max, du_max, v_max, then input): a
  // bound flag with one value gives both inputs that value (and the SISO spec its own), with two
  // (X1,X2) one per input; --box: the research code's box (ipilc::wood_berry_box) as u_min, u_max.
  bool mimo_given[6] = {false, false, false, false, false, false}, per_input = false, box = false;
  double mimo_bound[6][2] = {};
};

// A bound flag's value: one number (every input or output), or one per input (output) of --case
// wood-berry (X1,X2). kind: 0 u_min, 1 u_max, 2 du_max, 3 v_max, 4 y_min, 5 y_max.
bool parse_bound(const char* v, Options& o, int kind, std::optional<double>& siso) {
  std::vector<double> x;
  if (!parse_doubles(v, x) || x.size() < 1 || x.size() > 2) return false;
  if (x.size() == 1) siso = x[0];
  o.per_input = o.per_input || x.size() == 2;
  o.mimo_given[kind] = true;
  for (int i = 0; i < 2; ++i) o.mimo_bound[kind][i] = x[x.size() == 1 ? 0 : size_t(i)];
  return true;
}

// One flag: its parser (false: the value is not what `expects` says), and whether it describes the
// case (refused beside --case; --a --b --points --T are required without it).
struct Flag {
  const char* name;
  const char* expects;  // nullptr: the flag takes no value
  // adaptation: a case flag that --case wood-berry takes too (the multivariable adaptive model)
  enum Kind { option, case_flag, required, adaptation } kind;
  bool (*parse)(const char* v, Options& o);
};

// Types only: every rule on the values (horizons, weights, lambda0, times, targets) is the core's,
// checked by Controller::setup with the core's message (ipilc::message).
const Flag flags[] = {
    {"--case", "unstable, stable, stable-fixed, stable-disturbed or wood-berry", Flag::option,
     [](const char* v, Options& o) {
       o.name = v;
       return !std::strcmp(v, "unstable") || !std::strcmp(v, "stable") || !std::strcmp(v, "stable-fixed") ||
              !std::strcmp(v, "stable-disturbed") || !std::strcmp(v, "wood-berry");
     }},
    {"--a", "numbers a1,..,an", Flag::required, [](const char* v, Options& o) { return parse_doubles(v, o.spec.a); }},
    {"--b", "numbers b1,..,bm", Flag::required, [](const char* v, Options& o) { return parse_doubles(v, o.spec.b); }},
    {"--points", "t1:y1,..,ts:ys with integer times and numeric targets", Flag::required,
     [](const char* v, Options& o) { return parse_points(v, o.spec.times, o.spec.values); }},
    {"--T", "an integer up to 10000000 (firmware_sim's memory)", Flag::required,
     [](const char* v, Options& o) { return parse_int(v, std::numeric_limits<int>::min(), 10000000, o.spec.T); }},
    {"--N", "an integer", Flag::case_flag,
     [](const char* v, Options& o) { return parse_int(v, -1000000, 1000000, o.spec.N); }},
    {"--M", "an integer", Flag::case_flag,
     [](const char* v, Options& o) { return parse_int(v, -1000000, 1000000, o.spec.M); }},
    {"--Q", "a number", Flag::case_flag, [](const char* v, Options& o) { return parse_double(v, o.spec.Q); }},
    {"--S", "a number", Flag::case_flag, [](const char* v, Options& o) { return parse_double(v, o.spec.S); }},
    {"--gamma", "a number", Flag::case_flag, [](const char* v, Options& o) { return parse_double(v, o.spec.gamma); }},
    {"--lambda0", "a number", Flag::case_flag,
     [](const char* v, Options& o) { return o.have_lambda0 = parse_double(v, o.spec.settings.lambda0); }},
    {"--reference", "updating or fixed", Flag::case_flag,
     [](const char* v, Options& o) {
       o.fixed = !std::strcmp(v, "fixed");
       return o.fixed || !std::strcmp(v, "updating");
     }},
    {"--disturbance", "none or eq27", Flag::case_flag,
     [](const char* v, Options& o) {
       o.spec.eq27 = !std::strcmp(v, "eq27");
       return o.spec.eq27 || !std::strcmp(v, "none");
     }},
    {"--plant-a", "numbers a1,..,an", Flag::case_flag,
     [](const char* v, Options& o) { return parse_doubles(v, o.spec.plant_a); }},
    {"--plant-b", "numbers b1,..,bm", Flag::case_flag,
     [](const char* v, Options& o) { return parse_doubles(v, o.spec.plant_b); }},
    {"--adapt", "none or rls", Flag::adaptation,
     [](const char* v, Options& o) {
       o.spec.adapt = !std::strcmp(v, "rls");
       return o.spec.adapt || !std::strcmp(v, "none");
     }},
    {"--forgetting", "a number", Flag::adaptation,
     [](const char* v, Options& o) { return parse_double(v, o.spec.forgetting); }},
    {"--initial-covariance", "a number", Flag::adaptation,
     [](const char* v, Options& o) { return parse_double(v, o.spec.initial_covariance); }},
    {"--plant-gain", "four numbers G11,G12,G21,G22", Flag::option,
     [](const char* v, Options& o) {
       std::vector<double> g;
       if (!parse_doubles(v, g) || g.size() != 4) return false;
       for (int i = 0; i < 4; ++i) o.plant_gain[i] = g[size_t(i)];
       return o.have_plant_gain = true;
     }},
    {"--divergence", "a number", Flag::option,
     [](const char* v, Options& o) { return parse_double(v, o.spec.settings.divergence); }},
    {"--window", "an integer in 0..1000000", Flag::option,
     [](const char* v, Options& o) {
       int w = 0;
       const bool ok = parse_int(v, 0, 1000000, w);
       o.spec.settings.window = w;
       return ok;
     }},
    {"--tolerance", "a number", Flag::option,
     [](const char* v, Options& o) { return parse_double(v, o.spec.settings.tolerance); }},
    {"--growth", "a number", Flag::option,
     [](const char* v, Options& o) { return parse_double(v, o.spec.settings.growth); }},
    {"--iterations", "an integer in 1..1000000", Flag::option,
     [](const char* v, Options& o) { return parse_int(v, 1, 1000000, o.spec.iterations); }},
    {"--csv", "a file name", Flag::option, [](const char* v, Options& o) { return (o.csv = v) != nullptr; }},
    {"--float", nullptr, Flag::option, [](const char*, Options& o) { return o.use_float = true; }},
    {"--initial-reference", "smooth, linear or zero", Flag::option,
     [](const char* v, Options& o) {
       ipilc::InitialReference& r = o.spec.initial;
       if (!std::strcmp(v, "smooth"))
         r = ipilc::InitialReference::smooth;
       else if (!std::strcmp(v, "linear"))
         r = ipilc::InitialReference::linear;
       else if (!std::strcmp(v, "zero"))
         r = ipilc::InitialReference::zero;
       else
         return false;
       return true;
     }},
    {"--seed", "an unsigned integer", Flag::option,
     [](const char* v, Options& o) {
       char* end = nullptr;
       errno = 0;
       o.spec.seed = std::strtoull(v, &end, 10);
       return *v && *v != '-' && errno == 0 && *end == '\0';
     }},
    {"--fault-samples", "sample times t1,..,tj >= 0", Flag::option,
     [](const char* v, Options& o) { return o.have_fault_samples = parse_ints(v, o.spec.fault_samples); }},
    {"--fault-iteration", "an iteration >= 1", Flag::option,
     [](const char* v, Options& o) {
       return o.have_fault_iteration = parse_int(v, 1, 1000000, o.spec.fault_iteration);
     }},
    {"--abort-at", "K:T, an iteration >= 1 and a sample count >= 0", Flag::option,
     [](const char* v, Options& o) {
       const char* colon = std::strchr(v, ':');
       if (!colon) return false;
       const std::string k(v, size_t(colon - v));
       return parse_int(k.c_str(), 1, 1000000, o.spec.abort_iteration) &&
              parse_int(colon + 1, 0, std::numeric_limits<int>::max(), o.spec.abort_sample);
     }},
    // The actuator limits: numbers (nan and inf included); what they may be is the core's rule
    // (Constraints::check), reported with its message.
    {"--u-min", "a number (--case wood-berry: or one per input, X1,X2)", Flag::option,
     [](const char* v, Options& o) { return parse_bound(v, o, 0, o.spec.u_min); }},
    {"--u-max", "a number (--case wood-berry: or one per input, X1,X2)", Flag::option,
     [](const char* v, Options& o) { return parse_bound(v, o, 1, o.spec.u_max); }},
    {"--du-max", "a number (--case wood-berry: or one per input, X1,X2)", Flag::option,
     [](const char* v, Options& o) { return parse_bound(v, o, 2, o.spec.du_max); }},
    {"--v-max", "a number (--case wood-berry: or one per input, X1,X2)", Flag::option,
     [](const char* v, Options& o) { return parse_bound(v, o, 3, o.spec.v_max); }},
    {"--box", nullptr, Flag::option, [](const char*, Options& o) { return o.box = true; }},
    {"--y-min", "a number (--case wood-berry: or one per output, X1,X2)", Flag::option,
     [](const char* v, Options& o) { return parse_bound(v, o, 4, o.spec.y_min); }},
    {"--y-max", "a number (--case wood-berry: or one per output, X1,X2)", Flag::option,
     [](const char* v, Options& o) { return parse_bound(v, o, 5, o.spec.y_max); }},
    {"--fault-value", "nan, inf or -inf", Flag::option,
     [](const char* v, Options& o) {
       double& x = o.spec.fault_value;
       if (!std::strcmp(v, "nan"))
         x = std::numeric_limits<double>::quiet_NaN();
       else if (!std::strcmp(v, "inf"))
         x = std::numeric_limits<double>::infinity();
       else if (!std::strcmp(v, "-inf"))
         x = -std::numeric_limits<double>::infinity();
       else
         return false;
       return true;
     }},
};

// At most this many samples in one run (iterations x (T + 1)): about 10 s of simulation.
constexpr double max_samples = 2.0e9;
// eq. 27's w and --csv's records hold iterations x (T+1) values.
constexpr double max_stored_samples = 2.0e8;

// Named cases: the fixed-size <2, 2, 4, 3>; flag cases: dynamic sizes.
// --case wood-berry: the multivariable case (firmware_sim/mimo.hpp), k E_p on stdout, the CSV with a
// column per channel.
template <class Scalar, template <class, int, int, int, int, int, int> class Limiter>
int execute_wood_berry(const Options& o) {
  ipilc::Settings<Scalar> settings;
  settings.lambda0 = Scalar(ipilc::WoodBerry::lambda0);
  settings.divergence = Scalar(o.spec.settings.divergence);
  settings.window = o.spec.settings.window;
  settings.tolerance = Scalar(o.spec.settings.tolerance);
  settings.growth = Scalar(o.spec.settings.growth);
  fwsim::WoodBerrySpec spec;
  spec.iterations = o.spec.iterations;
  for (int i = 0; i < 4; ++i) spec.plant_gain[i / 2][i % 2] = o.plant_gain[i];
  spec.adapt = o.spec.adapt;
  spec.forgetting = o.spec.forgetting;
  spec.initial_covariance = o.spec.initial_covariance;
  for (int k = 0; k < 6; ++k) {
    spec.given[k] = o.mimo_given[k];
    for (int i = 0; i < 2; ++i) spec.bound[k][i] = o.mimo_bound[k][i];
  }
  if (o.box) {  // the research code's box: u_min and u_max of both inputs
    ipilc::wood_berry_box(spec.bound[0], spec.bound[1]);
    spec.given[0] = spec.given[1] = true;
  }
  fwsim::WoodBerryRun<Scalar, Limiter> sim(spec, settings);
  if (sim.status() != ipilc::Status::ok) return bad(ipilc::message(sim.status()));
  std::FILE* f = nullptr;
  if (o.csv) {
    f = std::fopen(o.csv, "w");
    if (!f) return bad(std::string("--csv: cannot open ") + o.csv + " for writing: " + std::strerror(errno));
  }
  const ipilc::Status status = sim.run();
  if (status != ipilc::Status::ok) return bad(ipilc::message(status));
  if (spec.adapt) {  // the model the next batch would use (A_1, then B_1..B_8, row by row), and the counts
    const auto& ctl = sim.controller();
    const auto& model = ctl.model();
    std::fprintf(stderr, "firmware_sim: adapted model a =");
    for (Index r = 0; r < model.a.rows(); ++r)
      for (Index c = 0; c < model.a.cols(); ++c) std::fprintf(stderr, " %.17g", double(model.a(r, c)));
    std::fprintf(stderr, ", b =");
    for (Index r = 0; r < model.b.rows(); ++r)
      for (Index c = 0; c < model.b.cols(); ++c) std::fprintf(stderr, " %.17g", double(model.b(r, c)));
    std::fprintf(stderr, " (stacked blocks, row by row); %d batch(es) without excitation, %d estimate(s) rejected\n",
                 int(ctl.unexcited()), int(ctl.rejected()));
  }
  bool grew = false, stalled = false;
  for (Index k = 0; k < sim.iterations(); ++k) {
    const size_t i = size_t(k);
    std::printf("%d %.17g\n", int(k + 1), double(sim.errors()[i]));
    report(k + 1, sim.faults()[i], sim.relaxed()[i], sim.predicted()[i], sim.measured()[i]);
    const ipilc::Status v = sim.verdicts()[size_t(k)];
    bool& seen = v == ipilc::Status::stalled ? stalled : grew;
    if (v != ipilc::Status::ok && !seen) {
      seen = true;
      std::fprintf(stderr, "firmware_sim: iteration %d: %s\n", int(k + 1), ipilc::message(v));
    }
  }
  if (f) {  // u(T) does not exist (conventions §1): nan
    constexpr Index T = ipilc::WoodBerry::T;
    std::fprintf(f, "k,t,y1,y2,u1,u2,r1,r2\n");
    for (Index k = 0; k < sim.iterations(); ++k)
      for (Index t = 0; t <= T; ++t) {
        const size_t i = size_t((k * (T + 1) + t) * 2), j = size_t((k * T + t) * 2);
        const double u1 = t < T ? double(sim.u()[j]) : std::nan(""), u2 = t < T ? double(sim.u()[j + 1]) : std::nan("");
        std::fprintf(f, "%d,%d,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", int(k + 1), int(t), double(sim.y()[i]),
                     double(sim.y()[i + 1]), u1, u2, double(sim.r()[i]), double(sim.r()[i + 1]));
      }
    if (std::fclose(f) != 0) return bad(std::string("--csv: cannot write ") + o.csv);
  }
  std::fflush(stdout);
  return 0;
}

template <template <class, int, int, int, int, int, int> class Limiter>
int dispatch(const Options& o) {
  constexpr int D = ipilc::Dynamic;
  if (o.name)
    return o.use_float ? execute<float, 2, 2, 4, 3, Limiter>(o.spec, o.csv)
                       : execute<double, 2, 2, 4, 3, Limiter>(o.spec, o.csv);
  return o.use_float ? execute<float, D, D, D, D, Limiter>(o.spec, o.csv)
                     : execute<double, D, D, D, D, Limiter>(o.spec, o.csv);
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  bool seen[sizeof(flags) / sizeof(flags[0])] = {};
  bool case_flags = false;
  int required = 0;  // of --a --b --points --T
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "-h" || arg == "--help") {
      std::printf("%s", usage_text);
      return 0;
    }
    size_t f = 0;
    while (f < sizeof(flags) / sizeof(flags[0]) && arg != flags[f].name) ++f;
    if (f == sizeof(flags) / sizeof(flags[0]))
      return bad(arg.rfind("--", 0) == 0 ? "unknown flag '" + arg + "'" : "unexpected argument '" + arg + "'");
    if (seen[f]) return bad(arg + " given twice");
    seen[f] = true;
    const Flag& flag = flags[f];
    const char* v = "";
    if (flag.expects) {
      if (i + 1 >= argc) return bad(arg + " needs a value");
      v = argv[++i];
    }
    if (!flag.parse(v, o)) return bad_value(flag.name, flag.expects, v);
    case_flags = case_flags || flag.kind == Flag::case_flag || flag.kind == Flag::required;
    o.adapt_flags = o.adapt_flags || flag.kind == Flag::adaptation;
    if (flag.kind == Flag::required) ++required;
  }

  Spec& spec = o.spec;
  if (o.have_fault_samples != o.have_fault_iteration) return bad("--fault-samples and --fault-iteration go together");
  if (o.fixed && o.have_lambda0 && o.spec.settings.lambda0 != ipilc::Defaults::lambda0)  // as Python's run()
    return bad("--lambda0 has no effect with --reference fixed (its lambda is 0, eq. 7): leave it out");
  if (o.have_fault_iteration && spec.fault_iteration > spec.iterations)
    return bad("--fault-iteration: must lie in 1..iterations");
  if (o.fixed) spec.settings.reference = ipilc::ReferenceMode::fixed;
  if (spec.abort_iteration > spec.iterations) return bad("--abort-at: the iteration must lie in 1..iterations");

  if (o.have_plant_gain && !(o.name && !std::strcmp(o.name, "wood-berry")))
    return bad("--plant-gain is for --case wood-berry (SISO: --plant-a, --plant-b)");
  if ((o.per_input || o.box) && !(o.name && !std::strcmp(o.name, "wood-berry")))
    return bad(
        "a bound of one value per input or output (X1,X2) and --box are for --case wood-berry (one input: one "
        "value)");
  if (o.name) {
    if (case_flags || (o.adapt_flags && std::strcmp(o.name, "wood-berry") != 0))
      return bad(
          "--case takes no case flags (--a --b --points --T --N --M --Q --S --gamma "
          "--lambda0 --reference --disturbance --plant-a --plant-b --adapt --forgetting "
          "--initial-covariance)");
    const std::string c = o.name;
    if (c == "wood-berry") {  // the multivariable case: its own run (firmware_sim/mimo.hpp)
      if (spec.abort_iteration || o.have_fault_iteration || o.fixed)
        return bad(
            "--case wood-berry takes --iterations, --float, --csv, --plant-gain, --adapt, --forgetting, "
            "--initial-covariance, the bounds (--u-min --u-max --du-max --v-max, --box, --y-min --y-max) and the "
            "supervisor's flags "
            "only (faults, abort and the fixed reference are SISO only so far)");
      if (o.box && (o.mimo_given[0] || o.mimo_given[1]))
        return bad("--box is u_min and u_max of both inputs: not with --u-min or --u-max");
      if (double(spec.iterations) * double(ipilc::WoodBerry::T + 1) > max_stored_samples)
        return bad("--case wood-berry keeps every batch: --iterations x 61 must not exceed 2e8 samples");
      if (o.mimo_given[4] || o.mimo_given[5])  // room for output limits at the case's fixed sizes
        return o.use_float ? execute_wood_berry<float, ipilc::QpOutputLimiter>(o)
                           : execute_wood_berry<double, ipilc::QpOutputLimiter>(o);
      return o.use_float ? execute_wood_berry<float, ipilc::QpLimiter>(o)
                         : execute_wood_berry<double, ipilc::QpLimiter>(o);
    }
    const bool stable = c != "unstable";
    Spec s = fwsim::paper_spec(ipilc::paper_cases[stable ? 1 : 0], c == "stable-fixed", c == "stable-disturbed");
    s.initial = spec.initial;
    s.iterations = spec.iterations;
    s.seed = spec.seed;
    s.fault_samples = spec.fault_samples;
    s.fault_iteration = spec.fault_iteration;
    s.fault_value = spec.fault_value;
    s.abort_iteration = spec.abort_iteration;
    s.abort_sample = spec.abort_sample;
    s.settings.divergence = spec.settings.divergence;
    s.settings.window = spec.settings.window;
    s.settings.tolerance = spec.settings.tolerance;
    s.settings.growth = spec.settings.growth;
    s.u_min = spec.u_min;
    s.u_max = spec.u_max;
    s.du_max = spec.du_max;
    s.v_max = spec.v_max;
    s.y_min = spec.y_min;
    s.y_max = spec.y_max;
    spec = s;
  } else if (required != 4) {
    return bad("give --case, or all of --a, --b, --points and --T");
  }
  for (int t : spec.fault_samples)
    if (t > spec.T) return bad("--fault-samples: sample times must lie in 0..T");
  if (spec.abort_iteration && spec.abort_sample > spec.T) return bad("--abort-at: the sample count must lie in 0..T");
  const double samples = double(spec.iterations) * double(spec.T + 1);
  if (samples > max_samples) return bad("--iterations x (--T + 1) must not exceed 2e9 samples (about 10 s)");
  if ((spec.eq27 || o.csv != nullptr) && samples > max_stored_samples)
    return bad("with eq. 27 or --csv, --iterations x (--T + 1) must not exceed 2e8 samples");
  // The work, from the sizes, before anything is computed: setup's gains (again after every batch
  // when adapting) and every sample's step at its worst.
  const Index n = Index(spec.a.size()), m = Index(spec.b.size());
  const ipilc::Cost setup = ipilc::setup_cost(n, m, spec.N, spec.M, spec.T, spec.bounded());
  const double step = ipilc::step_cost(n, m, spec.N, spec.M, spec.bounded());
  const double work = setup.work * (spec.adapt ? 1.0 + spec.iterations : 1.0) + samples * step;
  if (work > ipilc::long_work) {  // multiply-adds, about 10 s
    char message[200];
    std::snprintf(message, sizeof message,
                  "the run needs about %.2g multiply-adds (setup %.2g%s, at most %.3g a sample), more than %.2g "
                  "(about 10 s): lower --N, --M, --T or --iterations",
                  work, setup.work, spec.adapt ? " after every batch" : "", step, ipilc::long_work);
    return bad(message);
  }

  if (spec.outputs()) return dispatch<ipilc::QpOutputLimiter>(o);
  if (spec.bounded()) return dispatch<ipilc::QpLimiter>(o);
  return dispatch<ipilc::NoLimiter>(o);
}
