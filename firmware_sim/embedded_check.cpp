// Compiled with -fno-exceptions -fno-rtti -Wall -Wextra -Werror (IPILC_EMBEDDED): every core
// template instantiated, float and double, the paper's fixed sizes <2, 2, 4, 3> and dynamic sizes,
// so that all of the core's code meets the embedded flags, not only what firmware_sim calls.
#include "ipilc.hpp"
#include "ipilc/detail/paper_cases.hpp"
#include "retained.hpp"

#if defined(_GLIBCXX_IOSTREAM) || defined(_LIBCPP_IOSTREAM)
#error "the core headers must not include <iostream>"
#endif
#if defined(__cpp_exceptions) || defined(__EXCEPTIONS)
#error "the embedded check must be compiled with -fno-exceptions"
#endif
#if defined(__GXX_RTTI)
#error "the embedded check must be compiled with -fno-rtti"
#endif

namespace ipilc {

#define IPILC_INSTANTIATE(S, n, m, N, M)                                                                             \
  template struct Carima<S, n, m>;                                                                                   \
  template struct Gains<S, n, m, N, M>;                                                                              \
  template class Controller<S, n, m, N, M>;                                                                          \
  template class Controller<S, n, m, N, M, QpLimiter>;                                                               \
  template class Adaptive<S, n, m, N, M>;                                                                            \
  template class Adaptive<S, n, m, N, M, QpLimiter>;                                                                 \
  template class Rls<S, n, m>;                                                                                       \
  template class CarimaPlant<S, n, m>;                                                                               \
  template Status run<Controller<S, n, m, N, M>, CarimaPlant<S, n, m>, S>(                                           \
      Controller<S, n, m, N, M>&, CarimaPlant<S, n, m>&, Index, const Record<S>&, const RunOptions<S>&, NoObserver); \
  template Status run<Controller<S, n, m, N, M, QpLimiter>, CarimaPlant<S, n, m>, S>(                                \
      Controller<S, n, m, N, M, QpLimiter>&, CarimaPlant<S, n, m>&, Index, const Record<S>&, const RunOptions<S>&,   \
      NoObserver);

IPILC_INSTANTIATE(float, 2, 2, 4, 3)
IPILC_INSTANTIATE(double, 2, 2, 4, 3)
IPILC_INSTANTIATE(float, Dynamic, Dynamic, Dynamic, Dynamic)
IPILC_INSTANTIATE(double, Dynamic, Dynamic, Dynamic, Dynamic)
// m = 1: the past-input window v(t-m+1..t-1) is empty. (N = M = 1 is left out: GCC 12 -O2 reports
// a false -Warray-bounds in Eigen's packet loads inside Gains::compute for 1 x 1 scratch, on a
// branch taken only when the scratch holds a whole packet.)
IPILC_INSTANTIATE(float, 1, 1, 4, 3)
#undef IPILC_INSTANTIATE

// The multivariable adaptive model: the Wood-Berry column's sizes (the first-order model, n = 1,
// m = 8, N = 15, M = 3, 2 x 2), a 3 x 2 at fixed orders, and dynamic channels. Member by member: a
// whole-class instantiation would also instantiate the SISO forms (step(y) ...), which refuse
// ny, nu > 1 by a static_assert.
#define IPILC_INSTANTIATE_MIMO(S, n, m, N, M, ny, nu)                                                      \
  template void Rls<S, n, m, ny, nu>::reset(const Carima<S, n, m, ny, nu>&, S);                            \
  template void Rls<S, n, m, ny, nu>::begin();                                                             \
  template void Rls<S, n, m, ny, nu>::sample(const S*);                                                    \
  template void Rls<S, n, m, ny, nu>::skip(const S*);                                                      \
  template void Rls<S, n, m, ny, nu>::input(const S*);                                                     \
  template void Rls<S, n, m, ny, nu>::replace_input(Index, S);                                             \
  template bool Rls<S, n, m, ny, nu>::end(const RlsSettings<S>&);                                          \
  template void Rls<S, n, m, ny, nu>::abort();                                                             \
  template Carima<S, n, m, ny, nu> Rls<S, n, m, ny, nu>::model() const;                                    \
  template Status Adaptive<S, n, m, N, M, NoLimiter, ny, nu>::setup(                                       \
      const Carima<S, n, m, ny, nu>&, const Tuning<S, N, M, ny, nu>&, const Task<S>&, const Batch<S>&,     \
      const Settings<S>&, const Constraints<S>*, const RlsSettings<S>*);                                   \
  template void Adaptive<S, n, m, N, M, NoLimiter, ny, nu>::begin_batch();                                 \
  template void Adaptive<S, n, m, N, M, NoLimiter, ny, nu>::step(const S*, S*);                            \
  template S Adaptive<S, n, m, N, M, NoLimiter, ny, nu>::end_batch(const S*);                              \
  template Status Adaptive<S, n, m, N, M, NoLimiter, ny, nu>::applied(const S*);                           \
  template Status Adaptive<S, n, m, N, M, NoLimiter, ny, nu>::abort_batch();                               \
  template Status run<Adaptive<S, n, m, N, M, NoLimiter, ny, nu>, CarimaPlant<S, n, m, ny, nu>, S>(        \
      Adaptive<S, n, m, N, M, NoLimiter, ny, nu>&, CarimaPlant<S, n, m, ny, nu>&, Index, const Record<S>&, \
      const RunOptions<S>&, NoObserver);

IPILC_INSTANTIATE_MIMO(float, 1, 8, 15, 3, 2, 2)
IPILC_INSTANTIATE_MIMO(double, 1, 8, 15, 3, 2, 2)
IPILC_INSTANTIATE_MIMO(double, 2, 2, 4, 3, 3, 2)
IPILC_INSTANTIATE_MIMO(float, Dynamic, Dynamic, Dynamic, Dynamic, Dynamic, Dynamic)
IPILC_INSTANTIATE_MIMO(double, Dynamic, Dynamic, Dynamic, Dynamic, Dynamic, Dynamic)
#undef IPILC_INSTANTIATE_MIMO

template class SampleQp<float, 3>;
template class SampleQp<double, 3>;
template class SampleQp<float, Dynamic>;
template class SampleQp<double, Dynamic>;
template struct Tuning<float, 4, 3>;
template struct Tuning<double, 4, 3>;
template struct Tuning<float, Dynamic, Dynamic>;
template struct Tuning<double, Dynamic, Dynamic>;
template struct Settings<float>;
template struct Settings<double>;
template struct Task<float>;
template struct Task<double>;
template struct Batch<float>;
template struct Batch<double>;
template void initial_reference<float, VectorMap<float>>(InitialReference, const Task<float>&, VectorMap<float>&,
                                                         float);
template void initial_reference<double, VectorMap<double>>(InitialReference, const Task<double>&, VectorMap<double>&,
                                                           double);
template Task<float> task_of<float>(const PaperCase&, float*);
template Carima<float, 2, 2> model_of<float, 2, 2>(const PaperCase&);
template Carima<double, Dynamic, Dynamic> model_of<double, Dynamic, Dynamic>(const PaperCase&);
template Tuning<float, 4, 3> tuning_of<float, 4, 3>(const PaperCase&);
template Tuning<double, Dynamic, Dynamic> tuning_of<double, Dynamic, Dynamic>(const PaperCase&);

}  // namespace ipilc

namespace fwsim {  // the firmware's side of a restart (retained.hpp)
template struct Retained<float, 100>;
template struct Retained<double, 100>;
template struct Retained<float, 60, 2, 2>;  // the Wood-Berry column's memory
template std::uint32_t fingerprint<float, 2, 2, 4, 3, 1, 1>(const ipilc::Carima<float, 2, 2>&,
                                                            const ipilc::Tuning<float, 4, 3>&,
                                                            const ipilc::Task<float>&, ipilc::ReferenceMode, float,
                                                            const float*);
template std::uint32_t fingerprint<float, 1, 8, 15, 3, 2, 2>(const ipilc::Carima<float, 1, 8, 2, 2>&,
                                                             const ipilc::Tuning<float, 15, 3, 2, 2>&,
                                                             const ipilc::Task<float>&, ipilc::ReferenceMode, float,
                                                             const float*);
}  // namespace fwsim
