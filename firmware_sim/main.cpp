// firmware_sim: the paper's cases, or any case given by flags, run by the header-only core alone.
// Named cases use the fixed-size instantiation <2, 2, 4, 3>; flag cases the dynamic one.
// No exceptions, no RTTI, no iostream: it builds with the embedded flags (IPILC_EMBEDDED).
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "sim.hpp"

namespace {

using fwsim::Index;
using fwsim::Spec;

const char* const usage_text =
    "usage: firmware_sim --case unstable|stable|stable-fixed|stable-disturbed [options]\n"
    "       firmware_sim --a A1,..,An --b B1,..,Bm --points T1:Y1,..,Ts:Ys --T T [case flags] [options]\n"
    "case flags (not with --case; defaults in brackets):\n"
    "  --N N [4]  --M M [3]  --Q Q [5]  --S S [1] (multiples of the identity)\n"
    "  --lambda0 L [-0.8]  --reference updating|fixed [updating]  --disturbance none|eq27 [none]\n"
    "options:\n"
    "  --iterations K [30]  --float  --csv FILE  --initial-reference smooth|linear|zero [smooth]\n"
    "  --seed S [1] (eq. 27's generator)\n"
    "  --fault-samples T1,..,Tj --fault-iteration K [--fault-value nan|inf|-inf [nan]]\n"
    "  -h, --help\n"
    "output: one line per iteration on stdout, \"k E_p\" (%.17g); for each iteration with faults a\n"
    "line on stderr; --csv FILE: a header and k,t,y,u,r,w for t = 0..T of every iteration.\n"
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

bool parse_double(const char* s, double& out) {
  if (!s || !*s) return false;
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(s, &end);
  if (errno != 0 || *end != '\0' || !std::isfinite(v)) return false;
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
    if (!parse_int(t.c_str(), 1, std::numeric_limits<int>::max(), ti) || !parse_double(colon + 1, yi)) return false;
    times.push_back(ti);
    values.push_back(yi);
    return true;
  });
}

template <class Scalar, int n, int m, int N, int M>
int execute(const Spec& spec, const char* csv_path) {
  const bool csv = csv_path != nullptr;
  fwsim::Simulation<Scalar, n, m, N, M> sim(spec, csv);
  if (sim.status() != ipilc::Status::ok) return bad(std::string("the case: ") + ipilc::message(sim.status()));
  std::FILE* f = nullptr;
  if (csv) {
    f = std::fopen(csv_path, "w");
    if (!f) return bad(std::string("--csv: cannot open ") + csv_path + " for writing: " + std::strerror(errno));
  }
  sim.run();
  const Index T = sim.T();
  for (Index k = 0; k < sim.iterations(); ++k) {
    std::printf("%d %.17g\n", int(k + 1), double(sim.errors()[size_t(k)]));
    if (sim.faults()[size_t(k)] > 0)
      std::fprintf(stderr, "firmware_sim: iteration %d: %d fault(s): non-finite measurement or input, u(t,k-1) kept\n",
                   int(k + 1), int(sim.faults()[size_t(k)]));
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

}  // namespace

int main(int argc, char** argv) {
  Spec spec;
  const char* name = nullptr;
  const char* csv = nullptr;
  bool use_float = false, have_a = false, have_b = false, have_points = false, have_T = false;
  bool case_flag = false, have_fault_samples = false, have_fault_iteration = false, fixed = false;
  std::vector<std::string> seen;
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    if (flag == "-h" || flag == "--help") {
      std::printf("%s", usage_text);
      return 0;
    }
    if (flag.rfind("--", 0) != 0) return bad("unexpected argument '" + flag + "'");
    for (const std::string& s : seen)
      if (s == flag) return bad(flag + " given twice");
    seen.push_back(flag);
    if (flag == "--float") {
      use_float = true;
      continue;
    }
    static const char* const known[] = {"--case", "--iterations", "--csv", "--a", "--b", "--points", "--T", "--N",
                                        "--M", "--Q", "--S", "--lambda0", "--reference", "--initial-reference",
                                        "--disturbance", "--seed", "--fault-samples", "--fault-iteration",
                                        "--fault-value"};
    bool is_known = false;
    for (const char* k : known) is_known = is_known || flag == k;
    if (!is_known) return bad("unknown flag '" + flag + "'");
    if (i + 1 >= argc) return bad(flag + " needs a value");
    const char* v = argv[++i];
    const char* f = flag.c_str();
    long l = 0;
    if (flag == "--case") {
      name = v;
    } else if (flag == "--iterations") {
      if (!parse_int(v, 1, 1000000, spec.iterations)) return bad_value(f, "an integer in 1..1000000", v);
    } else if (flag == "--csv") {
      csv = v;
    } else if (flag == "--a") {
      if (!parse_doubles(v, spec.a)) return bad_value(f, "finite numbers a1,..,an", v);
      have_a = case_flag = true;
    } else if (flag == "--b") {
      if (!parse_doubles(v, spec.b)) return bad_value(f, "finite numbers b1,..,bm", v);
      have_b = case_flag = true;
    } else if (flag == "--points") {
      if (!parse_points(v, spec.times, spec.values))
        return bad_value(f, "t1:y1,..,ts:ys with integer times >= 1 and finite targets", v);
      have_points = case_flag = true;
    } else if (flag == "--T") {
      if (!parse_int(v, 1, 10000000, spec.T)) return bad_value(f, "an integer in 1..10000000", v);
      have_T = case_flag = true;
    } else if (flag == "--N" || flag == "--M") {
      if (!parse_int(v, 1, 10000, flag == "--N" ? spec.N : spec.M))
        return bad_value(f, "an integer in 1..10000", v);
      case_flag = true;
    } else if (flag == "--Q" || flag == "--S") {
      double& x = flag == "--Q" ? spec.Q : spec.S;
      if (!parse_double(v, x) || !(x > 0)) return bad_value(f, "a finite number > 0", v);
      case_flag = true;
    } else if (flag == "--lambda0") {
      if (!parse_double(v, spec.lambda0) || !(spec.lambda0 > -2 && spec.lambda0 < 0))
        return bad_value(f, "a number in (-2, 0) (eq. 7)", v);
      case_flag = true;
    } else if (flag == "--reference") {
      if (std::strcmp(v, "updating") != 0 && std::strcmp(v, "fixed") != 0)
        return bad_value(f, "updating or fixed", v);
      fixed = std::strcmp(v, "fixed") == 0;
      case_flag = true;
    } else if (flag == "--initial-reference") {
      if (std::strcmp(v, "smooth") == 0) spec.initial = ipilc::InitialReference::smooth;
      else if (std::strcmp(v, "linear") == 0) spec.initial = ipilc::InitialReference::linear;
      else if (std::strcmp(v, "zero") == 0) spec.initial = ipilc::InitialReference::zero;
      else return bad_value(f, "smooth, linear or zero", v);
    } else if (flag == "--disturbance") {
      if (std::strcmp(v, "none") != 0 && std::strcmp(v, "eq27") != 0)
        return bad_value(f, "none or eq27", v);
      spec.eq27 = std::strcmp(v, "eq27") == 0;
      case_flag = true;
    } else if (flag == "--seed") {
      char* end = nullptr;
      errno = 0;
      const unsigned long long s = std::strtoull(v, &end, 10);
      if (!*v || *v == '-' || errno != 0 || *end != '\0') return bad_value(f, "an unsigned integer", v);
      spec.seed = s;
    } else if (flag == "--fault-samples") {
      if (!parse_ints(v, spec.fault_samples)) return bad_value(f, "sample times t1,..,tj >= 0", v);
      have_fault_samples = true;
    } else if (flag == "--fault-iteration") {
      if (!parse_long(v, 1, 1000000, l)) return bad_value(f, "an iteration >= 1", v);
      spec.fault_iteration = int(l);
      have_fault_iteration = true;
    } else if (flag == "--fault-value") {
      if (std::strcmp(v, "nan") == 0) spec.fault_value = std::numeric_limits<double>::quiet_NaN();
      else if (std::strcmp(v, "inf") == 0) spec.fault_value = std::numeric_limits<double>::infinity();
      else if (std::strcmp(v, "-inf") == 0) spec.fault_value = -std::numeric_limits<double>::infinity();
      else return bad_value(f, "nan, inf or -inf", v);
    }
  }

  if (have_fault_samples != have_fault_iteration)
    return bad("--fault-samples and --fault-iteration go together");
  if (have_fault_iteration && spec.fault_iteration > spec.iterations)
    return bad("--fault-iteration: must lie in 1..iterations");
  if (fixed) spec.lambda0 = 0.0;  // fixed reference: r(.,k) = r(.,1)

  bool named = false;
  if (name) {
    if (case_flag) return bad("--case takes no case flags (--a --b --points --T --N --M --Q --S --lambda0 "
                              "--reference --disturbance)");
    const std::string c = name;
    const bool stable = c == "stable" || c == "stable-fixed" || c == "stable-disturbed";
    if (c != "unstable" && !stable) return bad_value("--case", "unstable, stable, stable-fixed or stable-disturbed", name);
    Spec s = fwsim::paper_spec(ipilc::paper_cases[stable ? 1 : 0], c == "stable-fixed", c == "stable-disturbed");
    s.initial = spec.initial;
    s.iterations = spec.iterations;
    s.seed = spec.seed;
    s.fault_samples = spec.fault_samples;
    s.fault_iteration = spec.fault_iteration;
    s.fault_value = spec.fault_value;
    spec = s;
    named = true;
  } else {
    if (!(have_a && have_b && have_points && have_T))
      return bad("give --case, or all of --a, --b, --points and --T");
  }
  for (int t : spec.fault_samples)
    if (t > spec.T) return bad("--fault-samples: sample times must lie in 0..T");
  // eq. 27's w and --csv's records hold iterations x (T+1) values: refuse what cannot fit.
  if ((spec.eq27 || csv != nullptr) && double(spec.iterations) * double(spec.T + 1) > 2.0e8)
    return bad("with eq. 27 or --csv, --iterations x (--T + 1) must not exceed 2e8 samples");

  constexpr int D = ipilc::Dynamic;
  if (named) return use_float ? execute<float, 2, 2, 4, 3>(spec, csv) : execute<double, 2, 2, 4, 3>(spec, csv);
  return use_float ? execute<float, D, D, D, D>(spec, csv) : execute<double, D, D, D, D>(spec, csv);
}
