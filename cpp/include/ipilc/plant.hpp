// The CARIMA plant simulator (conventions §1), apart from the controller: y(t) = -sum a_i y(t-i)
// + sum b_j u(t-j) + w(t), every batch from rest.
#pragma once

#include "ipilc/model.hpp"

namespace ipilc {

template <class Scalar, int n = Dynamic, int m = Dynamic>
class CarimaPlant {
 public:
  explicit CarimaPlant(const Carima<Scalar, n, m>& model) : model_(model) {
    y_.setZero(model.order_a());
    u_.setZero(model.order_b());
  }

  // A batch starts from rest: y(t) = u(t) = 0 for t < 0.
  void reset() {
    y_.setZero();
    u_.setZero();
  }

  // y(t) from the past and the disturbance w(t), eq. (1).
  Scalar output(Scalar w) {
    const Scalar y = model_.b.dot(u_) - model_.a.dot(y_) + w;
    push_front(y_, y);
    return y;
  }

  // u(t) enters the plant; it reaches the output from y(t+1) on.
  void input(Scalar u) { push_front(u_, u); }

 private:
  Carima<Scalar, n, m> model_;
  typename Carima<Scalar, n, m>::Sz::VecA y_;  // y(t-1), .., y(t-n)
  typename Carima<Scalar, n, m>::Sz::VecB u_;  // u(t-1), .., u(t-m)
};

}  // namespace ipilc
