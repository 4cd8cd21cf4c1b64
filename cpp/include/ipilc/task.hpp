// The point-to-point task of eq. (4): critical points and their targets over a batch t = 0..T. A
// constant description that views caller-owned arrays (static on a microcontroller). With ny
// outputs each point belongs to one output (docs/mimo.md): an output has its own critical times,
// or none (it is then free).
#pragma once

#include "ipilc/types.hpp"

namespace ipilc {

// The rule on a batch's length T: 1..max_T (the critical times are C ints).
inline Status check_length(Index T) { return T >= 1 && T <= max_T ? Status::ok : Status::task_length; }

template <class Scalar>
struct Task {
  const int* times;      // t_1 <= .. <= t_s, inside 1..T (strictly increasing for one output)
  const Scalar* values;  // y_r(t_1), .., y_r(t_s)
  Index s;
  Index T;
  const int* outputs = nullptr;  // the output of each point, ordered by time then output; null: all 0
  Index ny = 1;                  // outputs of the task

  int output(Index i) const { return outputs ? outputs[i] : 0; }

  Status check() const {
    if (check_length(T) != Status::ok) return Status::task_length;
    if (s < 1 || times == nullptr) return Status::times;
    for (Index i = 0; i < s; ++i)
      if (times[i] < 1 || times[i] > T) return Status::times;
    if (ny < 1) return Status::points;
    for (Index i = 0; i < s; ++i) {
      if (output(i) < 0 || output(i) >= ny) return Status::points;
      if (i > 0 && times[i] < times[i - 1]) return Status::times;
      if (i > 0 && times[i] == times[i - 1] && output(i) <= output(i - 1))
        return ny == 1 ? Status::times : Status::points;
    }
    return values == nullptr ? Status::targets : check_range(Status::targets, values, s, s);
  }
};

}  // namespace ipilc
