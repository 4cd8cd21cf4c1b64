// firmware_sim for a Cortex-M4F (QEMU mps2-an386): the paper's case 2 ("stable") with the updating
// reference, 30 iterations, in single precision, batch storage in static arrays, no heap (and, with
// IPILC_M4_ADAPTIVE, adaptive IPILC on a mismatched plant; with IPILC_M4_CONSTRAINED, the same case
// with actuator limits that bind, solved by the core's sample QP; with IPILC_M4_WOOD_BERRY, the
// multivariable Wood-Berry column, 2 outputs and 2 inputs; with IPILC_M4_WOOD_BERRY and
// IPILC_M4_BOX, the column with the research code's input box, solved by the sample QP of 6 moves;
// with IPILC_M4_WOOD_BERRY and IPILC_M4_OUTPUT_LIMITS, the column with y2's overshoot limited, the
// sample QP with its 30 output rows).
// Prints `k E_p` lines like the host `firmware_sim --case stable --float` (`--case wood-berry
// --float`), then `# ` lines with the heap count, the stack high-water mark and SysTick counts
// (instructions under `qemu -icount`).
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <new>
#include <optional>
#include <type_traits>

#include "ipilc.hpp"
#include "ipilc/detail/paper_cases.hpp"
#ifdef IPILC_M4_WOOD_BERRY
#include "ipilc/detail/wood_berry.hpp"
#endif

extern "C" void initialise_monitor_handles(void);

// -DIPILC_M4_BASELINE: the same image without the controller, the plant and the batch memory (same
// start-up, printf and semihosting), so that the controller's flash and RAM are the difference.
#ifdef IPILC_M4_BASELINE
constexpr bool baseline = true;
#else
constexpr bool baseline = false;
#endif
// -DIPILC_M4_ADAPTIVE: adaptive IPILC (ipilc::Adaptive, RLS between batches) with the fixed
// reference on a plant other than the model (b = 0.4, 0.9 instead of 1, 0.5), where the fixed
// model diverges: the flash, RAM, stack and instructions that adaptation adds.
#ifdef IPILC_M4_ADAPTIVE
constexpr bool adaptive = true;
#else
constexpr bool adaptive = false;
#endif
// -DIPILC_M4_CONSTRAINED: the plain image's case with actuator limits (conventions §10) that bind,
// Controller<..., QpLimiter>: the flash, RAM, stack and instructions that the QP adds.
#ifdef IPILC_M4_CONSTRAINED
constexpr bool constrained = true;
#else
constexpr bool constrained = false;
#endif
// -DIPILC_M4_WOOD_BERRY: the named multivariable case (detail/wood_berry.hpp) as the core runs it,
// ipilc::WoodBerryLoop<float>: Controller<float, 1, 8, 15, 3, NoLimiter, 2, 2> (one time constant
// per output row) against the exact column CarimaPlant<float, 2, 9, 2, 2>, T = 60, 6 critical points.
#ifdef IPILC_M4_WOOD_BERRY
constexpr bool wood_berry = true;
#else
constexpr bool wood_berry = false;
#endif
// -DIPILC_M4_BOX (with IPILC_M4_WOOD_BERRY): each input within 5 % of its steady value
// (ipilc::wood_berry_box), ipilc::WoodBerryLoop<float, ipilc::QpLimiter>.
#ifdef IPILC_M4_BOX
constexpr bool box = true;
static_assert(wood_berry, "IPILC_M4_BOX bounds the Wood-Berry image");
#else
constexpr bool box = false;
#endif
// -DIPILC_M4_OUTPUT_LIMITS (with IPILC_M4_WOOD_BERRY): y2 >= -1.02 (its target -1; the unconstrained
// learning overshoots to -1.107), ipilc::WoodBerryLoop<float, ipilc::QpOutputLimiter>: the soft output
// limits of conventions §10, with room for N ny = 30 output rows at these fixed sizes.
#ifdef IPILC_M4_OUTPUT_LIMITS
constexpr bool output_limits = true;
static_assert(wood_berry && !box, "IPILC_M4_OUTPUT_LIMITS limits the Wood-Berry image's outputs");
#else
constexpr bool output_limits = false;
#endif
static_assert(int(baseline) + int(adaptive) + int(constrained) + int(wood_berry) <= 1, "one image at a time");

// ---- Heap counter: every allocation entry point of newlib and libstdc++ (-Wl,--wrap=...) -------
extern "C" {
struct _reent;
volatile std::uint32_t heap_calls = 0;  // malloc-family calls and _sbrk calls
void* __real_malloc(std::size_t);
void* __real_calloc(std::size_t, std::size_t);
void* __real_realloc(void*, std::size_t);
void* __real__malloc_r(_reent*, std::size_t);
void* __real__calloc_r(_reent*, std::size_t, std::size_t);
void* __real__realloc_r(_reent*, void*, std::size_t);
void* __real__sbrk(std::ptrdiff_t);
void* __real_memalign(std::size_t, std::size_t);
int __real_posix_memalign(void**, std::size_t, std::size_t);
void* __real__memalign_r(_reent*, std::size_t, std::size_t);
void* __wrap_malloc(std::size_t n) {
  ++heap_calls;
  return __real_malloc(n);
}
void* __wrap_calloc(std::size_t c, std::size_t n) {
  ++heap_calls;
  return __real_calloc(c, n);
}
void* __wrap_realloc(void* p, std::size_t n) {
  ++heap_calls;
  return __real_realloc(p, n);
}
void* __wrap__malloc_r(_reent* r, std::size_t n) {
  ++heap_calls;
  return __real__malloc_r(r, n);
}
void* __wrap__calloc_r(_reent* r, std::size_t c, std::size_t n) {
  ++heap_calls;
  return __real__calloc_r(r, c, n);
}
void* __wrap__realloc_r(_reent* r, void* p, std::size_t n) {
  ++heap_calls;
  return __real__realloc_r(r, p, n);
}
void* __wrap__sbrk(std::ptrdiff_t n) {
  ++heap_calls;
  return __real__sbrk(n);
}
void* __wrap_memalign(std::size_t a, std::size_t n) {
  ++heap_calls;
  return __real_memalign(a, n);
}
int __wrap_posix_memalign(void** p, std::size_t a, std::size_t n) {
  ++heap_calls;
  return __real_posix_memalign(p, a, n);
}
void* __wrap__memalign_r(_reent* r, std::size_t a, std::size_t n) {
  ++heap_calls;
  return __real__memalign_r(r, a, n);
}
// -nostartfiles drops crti/crtn; __libc_init_array still calls these.
void _init(void) {}
void _fini(void) {}
extern std::uint32_t __stack_limit;
}

namespace {

// ---- SysTick (ARMv7-M): 24-bit down-counter on the core clock; under -icount it counts instructions
volatile std::uint32_t& SYST_CSR = *reinterpret_cast<volatile std::uint32_t*>(0xE000E010u);
volatile std::uint32_t& SYST_RVR = *reinterpret_cast<volatile std::uint32_t*>(0xE000E014u);
volatile std::uint32_t& SYST_CVR = *reinterpret_cast<volatile std::uint32_t*>(0xE000E018u);
inline std::uint32_t ticks() { return SYST_CVR; }
inline std::uint32_t elapsed(std::uint32_t from, std::uint32_t to) { return (from - to) & 0xFFFFFFu; }

// ---- Stack painting: fill the unused stack with a pattern, later find the deepest overwritten word
constexpr std::uint32_t paint_word = 0xA5C3E10Fu;
// Paints __stack_limit .. SP (exclusive) and returns the caller's SP; naked, so it has no frame.
__attribute__((naked, noinline)) std::uint32_t* paint_stack() {
  __asm volatile(
      "ldr r1, =__stack_limit\n\t"
      "ldr r2, =0xA5C3E10F\n\t"
      "mov r0, sp\n"
      "1: cmp r1, r0\n\t"
      "bhs 2f\n\t"
      "str r2, [r1], #4\n\t"
      "b 1b\n"
      "2: bx lr\n\t"
      ".ltorg");
}
std::uint32_t stack_used(const std::uint32_t* sp_at_paint) {  // bytes below sp_at_paint touched
  const std::uint32_t* p = &__stack_limit;
  while (p < sp_at_paint && *p == paint_word) ++p;
  return static_cast<std::uint32_t>(reinterpret_cast<std::uintptr_t>(sp_at_paint) -
                                    reinterpret_cast<std::uintptr_t>(p));
}

#ifndef IPILC_M4_WOOD_BERRY
// ---- The paper's case 2, read from ipilc::paper_cases and converted to float -------------------
const ipilc::PaperCase& stable_case() {
  for (const ipilc::PaperCase& c : ipilc::paper_cases)
    if (std::strcmp(c.name, "stable") == 0) return c;
  std::abort();
}
constexpr int n = 2, m = 2, N = 4, M = 3, T = 100, s = 4, K = 30;
static_assert(ipilc::paper_cases[1].T == T && ipilc::paper_cases[1].N == N && ipilc::paper_cases[1].M == M,
              "the static storage below is sized for case 2");

using Ctl = std::conditional_t<adaptive, ipilc::Adaptive<float, n, m, N, M>,
                               std::conditional_t<constrained, ipilc::Controller<float, n, m, N, M, ipilc::QpLimiter>,
                                                  ipilc::Controller<float, n, m, N, M>>>;
using Plant = ipilc::CarimaPlant<float, n, m>;

// Batch memory (y: T+1, u: T, r: T+1) and the task's targets, in static arrays.
float y_mem[T + 1], u_mem[T], r_mem[T + 1];
float values[s];
float errors[K];
std::optional<Ctl> ctl;  // constructed in place: no heap
std::optional<Plant> plant;

// The calls a firmware makes from its sampling loop, kept out of line so that they can be timed
// and their frames read from -fstack-usage.
__attribute__((noinline)) void ctl_begin() { ctl->begin_batch(); }
__attribute__((noinline)) float ctl_step(float y) { return ctl->step(y); }
__attribute__((noinline)) float ctl_end(float y) { return ctl->end_batch(y); }

// The plain image: case 2 with the updating reference, the plant the model.
[[maybe_unused]] ipilc::Status start(ipilc::Controller<float, n, m, N, M>& c, const ipilc::Carima<float, n, m>& model,
                                     const ipilc::Tuning<float, N, M>& tuning, const ipilc::Task<float>& task,
                                     const ipilc::Batch<float>& batch, float lambda0) {
  plant.emplace(model);
  return c.setup(model, tuning, task, batch, {ipilc::ReferenceMode::updating, lambda0});
}
[[maybe_unused]] void print_adaptation(const ipilc::Controller<float, n, m, N, M>&) {}

// The constrained image's limits: 60% of what the run without them uses, so that both bind.
// peak_u: max |u(t,k)| over k = 1..30, t = 0..99 of the plain image's (unconstrained) run;
// peak_du: max |u(t,k) - u(t-1,k)| (u(-1,k) = 0) of the run with the amplitude bounds alone (the
// unconstrained run's peak rate, 0.415077 at k = 1, t = 99, does not bind once the amplitude is
// limited: 60% of it is never reached). Computed once on the host with the Python package,
// pc = ipilc.paper_case("stable"):
//   u = ipilc.IPILC(pc.model, **pc.tuning).run(pc.task, 30, lambda0=pc.lambda0, dtype=numpy.float32).u
//   abs(u).max() = 1.270805 (k = 2, t = 98; the double run: 1.270807);
//   the same with constraints=ipilc.Constraints(u_min=-0.6 * peak_u, u_max=0.6 * peak_u) (in float):
//   abs(diff(u, prepend=0)).max() = 0.2443223 (k = 8, t = 47).
constexpr float peak_u = 1.270805f, peak_du = 0.2443223f;
const float u_lo = -0.6f * peak_u, u_hi = 0.6f * peak_u, du_hi = 0.6f * peak_du;
// One value for every sample (Bound size 1), no increment bound; viewed by the controller.
const ipilc::Constraints<float> limits{{&u_lo, 1}, {&u_hi, 1}, {&du_hi, 1}, {}};

[[maybe_unused]] ipilc::Status start(ipilc::Controller<float, n, m, N, M, ipilc::QpLimiter>& c,
                                     const ipilc::Carima<float, n, m>& model, const ipilc::Tuning<float, N, M>& tuning,
                                     const ipilc::Task<float>& task, const ipilc::Batch<float>& batch, float lambda0) {
  plant.emplace(model);
  return c.setup(model, tuning, task, batch, {ipilc::ReferenceMode::updating, lambda0}, &limits);
}
[[maybe_unused]] void print_adaptation(const ipilc::Controller<float, n, m, N, M, ipilc::QpLimiter>&) {
  std::printf("# bounds: u_min %.9g, u_max %.9g, du_max %.9g\n", double(u_lo), double(u_hi), double(du_hi));
}

// The adaptive image: the fixed reference, a plant with b = 0.4, 0.9, RLS with the core's defaults.
[[maybe_unused]] ipilc::Status start(ipilc::Adaptive<float, n, m, N, M>& c, const ipilc::Carima<float, n, m>& model,
                                     const ipilc::Tuning<float, N, M>& tuning, const ipilc::Task<float>& task,
                                     const ipilc::Batch<float>& batch, float lambda0) {
  ipilc::Carima<float, n, m> real = model;
  real.b << 0.4f, 0.9f;
  plant.emplace(real);
  const ipilc::RlsSettings<float> rls{};
  return c.setup(model, tuning, task, batch, {ipilc::ReferenceMode::fixed, lambda0}, nullptr, &rls);
}
[[maybe_unused]] void print_adaptation(const ipilc::Adaptive<float, n, m, N, M>& c) {
  const auto& est = c.model();
  std::printf("# adapted model: a %.9g %.9g, b %.9g %.9g; unexcited %d, rejected %d\n", double(est.a[0]),
              double(est.a[1]), double(est.b[0]), double(est.b[1]), int(c.unexcited()), int(c.rejected()));
}

// The one setup (checks, gains of eqs. 18-22) once, at start-up.
__attribute__((noinline)) ipilc::Status setup(const ipilc::PaperCase& pc) {
  const ipilc::Carima<float, n, m> model = ipilc::model_of<float, n, m>(pc);
  const ipilc::Task<float> task = ipilc::task_of(pc, values);  // the case's times, its targets in float
  ipilc::Batch<float> batch(y_mem, u_mem, r_mem, T);
  if (task.check() != ipilc::Status::ok) return task.check();
  ipilc::initial_reference(ipilc::InitialReference::smooth, task, batch.r);  // r(.,1)
  ctl.emplace();
  return start(*ctl, model, ipilc::tuning_of<float, N, M>(pc), task, batch, float(pc.lambda0));
}
#else
// ---- The Wood-Berry column: controller, plant, batch memory and targets in one static object ----
using Loop = std::conditional_t<box, ipilc::WoodBerryLoop<float, ipilc::QpLimiter>,
                                std::conditional_t<output_limits, ipilc::WoodBerryLoop<float, ipilc::QpOutputLimiter>,
                                                   ipilc::WoodBerryLoop<float>>>;
constexpr int T = Loop::T, K = 30;
// The output limits (one value per output, Bound size ny), viewed by the controller.
const float y_lo[Loop::ny] = {-__builtin_inff(), -1.02f};
const ipilc::Constraints<float> y_limits{{}, {}, {}, {}, {y_lo, Loop::ny}, {}};
float errors[K];
std::optional<Loop> loop;  // constructed in place: no heap

// The step, kept out of line so that it can be timed and its frame read from -fstack-usage
// (Loop::batch makes begin_batch and end_batch).
__attribute__((noinline)) void ctl_step(const float* y, float* u) { loop->ctl.step(y, u); }

// The one setup (the plant's model, checks, gains) once, at start-up; the named case's settings
// (and the box, which the loop holds).
__attribute__((noinline)) ipilc::Status setup() {
  loop.emplace();
  return loop->setup(Loop::settings(), box ? loop->box() : (output_limits ? &y_limits : nullptr));
}
#endif

// Overhead of one ticks()..ticks() pair with nothing between, and SysTick ticks per instruction
// from a loop of known length (2 instructions per pass: subs, bne).
std::uint32_t empty_interval() {
  const std::uint32_t a = ticks();
  const std::uint32_t b = ticks();
  return elapsed(a, b);
}
std::uint32_t known_loop(std::uint32_t passes) {
  const std::uint32_t a = ticks();
  __asm volatile(
      "1: subs %0, %0, #1\n\t"
      "bne 1b"
      : "+r"(passes)::"cc");
  const std::uint32_t b = ticks();
  return elapsed(a, b);
}

}  // namespace

int main() {
  initialise_monitor_handles();
  SYST_RVR = 0xFFFFFFu;
  SYST_CVR = 0;
  SYST_CSR = 0x5u;  // enable, core clock, no interrupt

  // The counter must see an allocation, or a zero below would prove nothing.
  const std::uint32_t h0 = heap_calls;
  void* volatile probe = std::malloc(16);
  std::free(probe);
  const std::uint32_t heap_probe = heap_calls - h0;

#ifndef IPILC_M4_WOOD_BERRY
  const ipilc::PaperCase& pc = stable_case();
#endif
  std::uint32_t* sp = paint_stack();
  const std::uint32_t heap_setup0 = heap_calls;
#ifndef IPILC_M4_WOOD_BERRY
  const ipilc::Status st = baseline ? ipilc::Status::ok : setup(pc);
#else
  const ipilc::Status st = setup();
#endif
  const std::uint32_t heap_setup = heap_calls - heap_setup0;
  const std::uint32_t stack_setup = stack_used(sp);
  if (st != ipilc::Status::ok) {
    std::printf("# setup failed: %s\n", ipilc::message(st));
    return 1;
  }

  // The batches: nothing is printed until they are over (printf may allocate).
  sp = paint_stack();
  const std::uint32_t overhead = empty_interval();
  std::uint64_t step_ticks = 0;
  std::uint32_t step_max = 0, step_min = 0xFFFFFFu, steps = 0;
  std::uint32_t faults = 0, relaxed = 0;
  // Per batch: the largest mean step (its ticks) and the worst single step, with where they were.
  std::uint32_t batch_worst_ticks = 0, batch_worst_k = 0, worst_k = 0, worst_t = 0;
  // The inputs applied (what the plant got): their range and largest rate, u(-1,k) = 0.
  float u_min_seen = 0.0f, u_max_seen = 0.0f, rate_max_seen = 0.0f;
  const std::uint32_t heap_batches0 = heap_calls;
#ifdef IPILC_M4_WOOD_BERRY
  // The inputs' range over both channels, the largest rate of either; each input's own range.
  float seen_lo[Loop::nu] = {1e30f, 1e30f}, seen_hi[Loop::nu] = {-1e30f, -1e30f};
  float y_seen_lo[Loop::ny] = {1e30f, 1e30f};  // each output's least measured value, t = 1..T-1
  std::uint32_t predicted = 0, measured = 0;   // output limits broken (Controller::predicted, measured)
  for (int k = 0; k < K; ++k) {
    std::uint32_t batch_ticks = 0;
    float u_last[Loop::nu] = {};
    errors[k] = loop->batch([&](ipilc::Index t, const float* y, float* u) {
      for (int o = 0; o < Loop::ny && t > 0; ++o) y_seen_lo[o] = y[o] < y_seen_lo[o] ? y[o] : y_seen_lo[o];
      const std::uint32_t a = ticks();
      ctl_step(y, u);
      const std::uint32_t d = elapsed(a, ticks()) - overhead;
      step_ticks += d;
      batch_ticks += d;
      if (d > step_max) {
        step_max = d;
        worst_k = std::uint32_t(k + 1);
        worst_t = std::uint32_t(t);
      }
      step_min = d < step_min ? d : step_min;
      ++steps;
      for (int i = 0; i < Loop::nu; ++i) {
        u_min_seen = u[i] < u_min_seen ? u[i] : u_min_seen;
        u_max_seen = u[i] > u_max_seen ? u[i] : u_max_seen;
        const float rate = u[i] > u_last[i] ? u[i] - u_last[i] : u_last[i] - u[i];
        rate_max_seen = rate > rate_max_seen ? rate : rate_max_seen;
        u_last[i] = u[i];
        seen_lo[i] = u[i] < seen_lo[i] ? u[i] : seen_lo[i];
        seen_hi[i] = u[i] > seen_hi[i] ? u[i] : seen_hi[i];
      }
    });
    faults += static_cast<std::uint32_t>(loop->ctl.faults());
    relaxed += static_cast<std::uint32_t>(loop->ctl.relaxed());
    predicted += static_cast<std::uint32_t>(loop->ctl.predicted());
    measured += static_cast<std::uint32_t>(loop->ctl.measured());
    if (batch_ticks > batch_worst_ticks) {
      batch_worst_ticks = batch_ticks;
      batch_worst_k = std::uint32_t(k + 1);
    }
  }
#else
  if constexpr (!baseline) {
    for (int k = 0; k < K; ++k) {
      ctl_begin();
      plant->reset();
      std::uint32_t batch_ticks = 0;
      float u_last = 0.0f;
      for (int t = 0; t < T; ++t) {
        const float y = plant->output(0.0f);
        const std::uint32_t a = ticks();
        const float u = ctl_step(y);
        const std::uint32_t d = elapsed(a, ticks()) - overhead;
        step_ticks += d;
        batch_ticks += d;
        if (d > step_max) {
          step_max = d;
          worst_k = std::uint32_t(k + 1);
          worst_t = std::uint32_t(t);
        }
        step_min = d < step_min ? d : step_min;
        ++steps;
        u_min_seen = u < u_min_seen ? u : u_min_seen;
        u_max_seen = u > u_max_seen ? u : u_max_seen;
        const float rate = u > u_last ? u - u_last : u_last - u;
        rate_max_seen = rate > rate_max_seen ? rate : rate_max_seen;
        u_last = u;
        plant->input(u);
      }
      errors[k] = ctl_end(plant->output(0.0f));
      faults += static_cast<std::uint32_t>(ctl->faults());
      relaxed += static_cast<std::uint32_t>(ctl->relaxed());
      if (batch_ticks > batch_worst_ticks) {
        batch_worst_ticks = batch_ticks;
        batch_worst_k = std::uint32_t(k + 1);
      }
    }
  }
#endif
  const std::uint32_t heap_batches = heap_calls - heap_batches0;
  const std::uint32_t stack_batches = stack_used(sp);
  const std::uint32_t loop_passes = 10000;
  const std::uint32_t loop_ticks = known_loop(loop_passes) - overhead;

  for (int k = 0; k < K; ++k) std::printf("%d %.17g\n", k + 1, static_cast<double>(errors[k]));
  std::printf("# faults %lu\n", static_cast<unsigned long>(faults));
  std::printf("# heap calls: probe %lu, setup %lu, batches %lu\n", static_cast<unsigned long>(heap_probe),
              static_cast<unsigned long>(heap_setup), static_cast<unsigned long>(heap_batches));
  std::printf("# stack bytes: setup %lu, batches %lu\n", static_cast<unsigned long>(stack_setup),
              static_cast<unsigned long>(stack_batches));
  std::printf("# systick: overhead %lu, known loop %lu passes %lu ticks\n", static_cast<unsigned long>(overhead),
              static_cast<unsigned long>(loop_passes), static_cast<unsigned long>(loop_ticks));
  std::printf("# step ticks: total %llu, steps %lu, min %lu, max %lu\n", static_cast<unsigned long long>(step_ticks),
              static_cast<unsigned long>(steps), static_cast<unsigned long>(step_min),
              static_cast<unsigned long>(step_max));
  const double ticks_per_insn = double(loop_ticks) / (2.0 * loop_passes);  // 25.6 under -icount shift=10
  if (steps > 0) {
    std::printf("# instructions per step: mean %.1f, min %.1f, max %.1f\n", double(step_ticks) / steps / ticks_per_insn,
                step_min / ticks_per_insn, step_max / ticks_per_insn);
    std::printf(
        "# instructions per step by batch: worst batch mean %.1f (batch %lu), worst step %.1f (batch %lu, t %lu)\n",
        double(batch_worst_ticks) / T / ticks_per_insn, static_cast<unsigned long>(batch_worst_k),
        step_max / ticks_per_insn, static_cast<unsigned long>(worst_k), static_cast<unsigned long>(worst_t));
  }
  std::printf("# inputs: min %.9g, max %.9g, max rate %.9g; relaxed %lu\n", double(u_min_seen), double(u_max_seen),
              double(rate_max_seen), static_cast<unsigned long>(relaxed));
#ifndef IPILC_M4_WOOD_BERRY
  if (!baseline) print_adaptation(*ctl);
#endif
  bool within = true;  // the constrained image: amplitude exactly, rate up to the QP's rounding allowance
#ifndef IPILC_M4_WOOD_BERRY
  if constexpr (constrained)
    within = u_min_seen >= u_lo && u_max_seen <= u_hi && rate_max_seen <= du_hi * (1.0f + 64.0f * __FLT_EPSILON__);
#else
  if constexpr (box) {  // each input inside its own box, exactly
    float lo[Loop::nu], hi[Loop::nu];
    ipilc::wood_berry_box(lo, hi);
    for (int i = 0; i < Loop::nu; ++i) {
      within = within && seen_lo[i] >= lo[i] && seen_hi[i] <= hi[i];
      std::printf("# input %d: min %.9g, max %.9g, box [%.9g, %.9g]\n", i + 1, double(seen_lo[i]), double(seen_hi[i]),
                  double(lo[i]), double(hi[i]));
    }
  }
  if constexpr (output_limits)  // on the column, not the model: the limit is kept on the predictions
    std::printf("# outputs: y1 min %.9g, y2 min %.9g, y2 limit %.9g; predicted %lu, measured %lu\n",
                double(y_seen_lo[0]), double(y_seen_lo[1]), double(y_lo[1]), static_cast<unsigned long>(predicted),
                static_cast<unsigned long>(measured));
#endif
  const bool ok = heap_probe >= 1 && heap_batches == 0 && faults == 0 && within;
  std::printf("# %s\n", ok ? "ok" : "FAILED");
  return ok ? 0 : 1;
}
