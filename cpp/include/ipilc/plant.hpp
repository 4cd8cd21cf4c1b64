// The CARIMA plant simulator (conventions §1), apart from the controller: y(t) = -sum A_i y(t-i)
// + sum B_j u(t-j) + w(t), every batch from rest; ny outputs and nu inputs (SISO: 1 and 1).
#pragma once

#include "ipilc/model.hpp"

namespace ipilc {

template <class Scalar, int n = Dynamic, int m = Dynamic, int ny = 1, int nu = 1>
class CarimaPlant {
 public:
  using Model = Carima<Scalar, n, m, ny, nu>;
  using Sz = typename Model::Sz;
  static constexpr bool siso = ny == 1 && nu == 1;

  explicit CarimaPlant(const Model& model) : model_(model) {
    const Index p = model.outputs(), q = model.inputs();
    y_.setZero(model.order_a() * p);
    u_.setZero(model.order_b() * q);
    // Row r of eq. (1) as weights of the histories: arow_(i p + c, r) = A_{i+1}(r, c), brow_(j q + c,
    // r) = B_{j+1}(r, c). SISO: a and b themselves, which output(w) uses.
    if constexpr (!siso) {
      arow_.resize(y_.size(), p);
      brow_.resize(u_.size(), p);
      for (Index r = 0; r < p; ++r) {
        for (Index i = 0; i < model.order_a(); ++i)
          for (Index c = 0; c < p; ++c) arow_(i * p + c, r) = model.a(i * p + r, c);
        for (Index j = 0; j < model.order_b(); ++j)
          for (Index c = 0; c < q; ++c) brow_(j * q + c, r) = model.b(j * p + r, c);
      }
    }
  }

  Index outputs() const { return model_.outputs(); }
  Index inputs() const { return model_.inputs(); }

  // A batch starts from rest: y(t) = u(t) = 0 for t < 0.
  void reset() {
    y_.setZero();
    u_.setZero();
  }

  // y(t) from the past and the disturbance w(t), eq. (1). (SISO)
  Scalar output(Scalar w) {
    static_assert(ny == 1 && nu == 1, "output(w) is SISO: output(w, y) with ny values");
    const Scalar y = model_.b.dot(u_) - model_.a.dot(y_) + w;
    push_front(y_, y);
    return y;
  }

  // The ny outputs y(t) into y, from the past and the disturbance w(t) (ny values, or null: none).
  void output(const Scalar* w, Scalar* y) {
    if constexpr (siso) {
      y[0] = output(w ? w[0] : Scalar(0));
    } else {
      const Index p = outputs();
      for (Index r = 0; r < p; ++r) y[r] = brow_.col(r).dot(u_) - arow_.col(r).dot(y_) + (w ? w[r] : Scalar(0));
      push_front(y_, y, p);
    }
  }

  // u(t) enters the plant; it reaches the output from y(t+1) on.
  void input(Scalar u) {
    static_assert(ny == 1 && nu == 1, "input(u) is SISO: input(u) with nu values");
    push_front(u_, u);
  }
  void input(const Scalar* u) { push_front(u_, u, inputs()); }

 private:
  Model model_;
  typename Sz::VecA y_;                                // y(t-1), .., y(t-n), ny values each
  typename Sz::VecB u_;                                // u(t-1), .., u(t-m), nu values each
  Eigen::Matrix<Scalar, siso ? 0 : Sz::na, ny> arow_;  // (SISO: empty)
  Eigen::Matrix<Scalar, siso ? 0 : Sz::nb, ny> brow_;
};

}  // namespace ipilc
