// Actuator limits (conventions §10): the bounds of the constrained step, a constant description that
// views caller-owned values, and the actuator model of a simulated run.
#pragma once

#include <cmath>
#include <limits>

#include "ipilc/types.hpp"

namespace ipilc {

// One bound over the batch, for nu inputs: absent (size 0), one value for every sample and input
// (size 1), one value per input for every sample (size nu), or one value per sample and input, time-major
// (size T nu: entry t nu + i; SISO: one per sample t = 0..T-1).
template <class Scalar>
struct Bound {
  const Scalar* values = nullptr;
  Index size = 0;

  bool given() const { return size > 0; }
  // Its layout, the one rule for all readers (at(), Limits): the strides of a sample and of an input.
  Index sample_stride(Index nu) const { return size <= 1 || size == nu ? 0 : nu; }
  Index input_stride() const { return size > 1 ? 1 : 0; }
  // The bound at sample t on input i of nu; `none` when absent.
  Scalar at(Index t, Scalar none, Index i = 0, Index nu = 1) const {
    return size == 0 ? none : values[t * sample_stride(nu) + i * input_stride()];
  }
};

// Bound `kind` (0 u_min, 1 u_max, 2 du_max, 3 v_max, as Limits::from; 4 y_min, 5 y_max) given in
// From, in the precision To rounded inward: the lower bounds u_min and y_min up, the others down,
// so that a value the rounded bound admits keeps the bound as given (a float run of double bounds).
// NaN and infinities pass as they are.
template <class To, class From>
To bound_in(From v, int kind) {
  To r = To(v);
  const bool lower = kind == 0 || kind == 4;
  if (lower ? From(r) < v : From(r) > v)  // NaN compares false
    r = std::nextafter(r, lower ? std::numeric_limits<To>::infinity() : -std::numeric_limits<To>::infinity());
  return r;
}

// The bounds of the constrained step (conventions §10), each optional, on every input i:
//   amplitude  u_min(t) <= u_i(t,k) <= u_max(t)              (hard: never relaxed)
//   rate       |u_i(t,k) - u_i(t-1,k)| <= du_max(t)          (u(-1,k) = 0: every batch starts at rest)
//   increment  |u_i(t,k) - u_i(t,k-1)| <= v_max(t)
// An infinite value is no bound at that sample. Each input's bounds couple its own moves only.
// Output limits, soft (detail/qp.hpp, SampleQp::solve_outputs): y_min(t) <= y_o(t,k) <= y_max(t) for
// every output o at t = 1..T, on the predicted outputs of each sample's horizon; held wherever the
// input bounds allow, else broken as little as the exact penalty weighs. Their layout is the input
// bounds' with outputs for inputs: 1, ny or T ny values (entry (t-1) ny + o for sample t).
template <class Scalar>
struct Constraints {
  Bound<Scalar> u_min, u_max, du_max, v_max;
  Bound<Scalar> y_min{}, y_max{};

  bool any() const { return u_min.given() || u_max.given() || du_max.given() || v_max.given() || outputs(); }
  bool outputs() const { return y_min.given() || y_max.given(); }

  // Sizes 0, 1, nu or T nu (Bound); u_min < inf, u_max > -inf and u_min <= u_max at every t and
  // input; du_max, v_max >= 0 (inf allowed); no NaN anywhere.
  Status check(Index T, Index nu = 1, Index ny = 1) const {
    for (const Bound<Scalar>* b : {&u_min, &u_max, &du_max, &v_max})
      if (b->size < 0 || (b->size > 1 && b->size != nu && b->size != T * nu) || (b->size > 0 && b->values == nullptr))
        return Status::bound_length;
    for (const Bound<Scalar>* b : {&y_min, &y_max})
      if (b->size < 0 || (b->size > 1 && b->size != ny && b->size != T * ny) || (b->size > 0 && b->values == nullptr))
        return Status::bound_length;
    {
      const Scalar inf = std::numeric_limits<Scalar>::infinity();
      const Index count = y_min.size > ny || y_max.size > ny ? T : 1;
      for (Index t = 0; t < count; ++t)
        for (Index o = 0; o < ny; ++o) {
          const Scalar lo = y_min.at(t, -inf, o, ny), hi = y_max.at(t, inf, o, ny);
          if (!(lo <= hi) || lo == inf || hi == -inf) return Status::output_bounds;  // NaN too
        }
    }
    const Scalar inf = std::numeric_limits<Scalar>::infinity();
    const Index count = u_min.size > nu || u_max.size > nu ? T : 1;
    for (Index t = 0; t < count; ++t)
      for (Index i = 0; i < nu; ++i) {
        const Scalar lo = u_min.at(t, -inf, i, nu), hi = u_max.at(t, inf, i, nu);
        if (!(lo <= hi) || lo == inf || hi == -inf) return Status::amplitude_bounds;  // NaN too
      }
    for (Index t = 0; t < du_max.size; ++t)
      if (!(du_max.values[t] >= Scalar(0))) return Status::rate_bound;
    for (Index t = 0; t < v_max.size; ++t)
      if (!(v_max.values[t] >= Scalar(0))) return Status::increment_bound;
    return Status::ok;
  }
};

// The bounds as the step reads them: each a pointer and two strides, a sample's (0: the same
// values at every sample) and an input's (0: the same value for every input), an absent one the
// infinite value, so that a read has no branch.
template <class Scalar>
class Limits {
 public:
  Limits() : Limits(Constraints<Scalar>{}) {}
  explicit Limits(const Constraints<Scalar>& c, Index nu = 1) {
    set(0, c.u_min, &none_[0], nu);
    set(1, c.u_max, &none_[1], nu);
    set(2, c.du_max, &none_[1], nu);
    set(3, c.v_max, &none_[1], nu);
    rate_ = c.du_max.given();
    increment_ = c.v_max.given();
    scalar_ = stride_[0] == 0 && stride_[1] == 0 && stride_[2] == 0 && stride_[3] == 0;
    inputs_ = nu;
  }
  Index inputs() const { return inputs_; }  // nu: the layout the bounds were read in
  Scalar u_min(Index t, Index i = 0) const { return p_[0][t * stride_[0] + i * istride_[0]]; }
  Scalar u_max(Index t, Index i = 0) const { return p_[1][t * stride_[1] + i * istride_[1]]; }
  Scalar du_max(Index t, Index i = 0) const { return p_[2][t * stride_[2] + i * istride_[2]]; }
  Scalar v_max(Index t, Index i = 0) const { return p_[3][t * stride_[3] + i * istride_[3]]; }
  // Bound `kind` (0 u_min, 1 u_max, 2 du_max, 3 v_max) from sample t on, input i: entry j * stride(kind)
  // for sample t+j.
  const Scalar* from(int kind, Index t, Index i = 0) const { return p_[kind] + t * stride_[kind] + i * istride_[kind]; }
  Index stride(int kind) const { return stride_[kind]; }
  bool rate() const { return rate_; }            // du_max given
  bool increment() const { return increment_; }  // v_max given
  bool scalar() const { return scalar_; }        // every bound the same at every sample: all sample strides 0

 private:
  void set(int i, const Bound<Scalar>& b, const Scalar* none, Index nu) {
    p_[i] = b.given() ? b.values : none;
    stride_[i] = b.sample_stride(nu);
    istride_[i] = b.input_stride();
  }
  static constexpr Scalar none_[2] = {-std::numeric_limits<Scalar>::infinity(),
                                      std::numeric_limits<Scalar>::infinity()};
  const Scalar* p_[4];
  Index stride_[4], istride_[4], inputs_;
  bool rate_, increment_, scalar_;
};

// A simulated actuator (run()): the plant receives the command rate-limited against the input it
// received at the previous sample (0 at t = 0), then saturated,
//   u_a(t) = clamp(clamp(u(t), u_a(t-1) - du_max, u_a(t-1) + du_max), u_min, u_max);
// the controller does not know these limits. feedback: the applied input is written back into the
// batch memory (Controller::applied), so that the controller learns from what the plant got.
template <class Scalar>
struct Actuator {
  Scalar u_min = -std::numeric_limits<Scalar>::infinity();
  Scalar u_max = std::numeric_limits<Scalar>::infinity();
  Scalar du_max = std::numeric_limits<Scalar>::infinity();
  bool feedback = true;

  Status check() const {
    const bool ok = u_min <= u_max && u_min != std::numeric_limits<Scalar>::infinity() &&
                    u_max != -std::numeric_limits<Scalar>::infinity() && du_max >= Scalar(0);
    return ok ? Status::ok : Status::actuator;
  }
  Scalar apply(Scalar u, Scalar last) const {
    const Scalar rated = u < last - du_max ? last - du_max : (u > last + du_max ? last + du_max : u);
    return rated < u_min ? u_min : (rated > u_max ? u_max : rated);
  }
};

}  // namespace ipilc
