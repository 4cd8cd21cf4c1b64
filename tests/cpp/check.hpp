// A minimal test harness: CHECK counts failures, main returns their number (ctest reads it).
#pragma once

#include <cmath>
#include <cstdio>

inline int& check_failures() {
  static int n = 0;
  return n;
}

#define CHECK(cond)                                                        \
  do {                                                                     \
    if (!(cond)) {                                                         \
      std::printf("%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #cond); \
      ++check_failures();                                                  \
    }                                                                      \
  } while (0)

// |x - y| <= tol * max(1, |y|)
inline bool close(double x, double y, double tol) { return std::fabs(x - y) <= tol * std::fmax(1.0, std::fabs(y)); }

inline int report(const char* name) {
  std::printf("%s: %s (%d failure(s))\n", name, check_failures() ? "FAILED" : "ok", check_failures());
  return check_failures() == 0 ? 0 : 1;
}
