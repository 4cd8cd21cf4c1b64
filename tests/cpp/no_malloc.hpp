// Include first, before any Eigen header: turns on Eigen's runtime malloc check and counts Eigen's
// assertion failures (the malloc guard is one) instead of aborting, so a test can also show that
// the guard is live. The check compiles away under NDEBUG, hence the #error.
#pragma once

#ifdef NDEBUG
#error "this test needs live Eigen asserts: build it without NDEBUG (tests/cpp/CMakeLists.txt adds -UNDEBUG)"
#endif

static int eigen_assert_failures = 0;
#define eigen_assert(x)                \
  do {                                 \
    if (!(x)) ++eigen_assert_failures; \
  } while (0)
#define EIGEN_RUNTIME_NO_MALLOC
