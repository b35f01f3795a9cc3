// FUZZ_CHECK: a property that must hold for every input. A violation is a
// finding, so it aborts (libFuzzer then saves the input as a crash).
#ifndef POLICY_REUSE_TESTS_FUZZ_FUZZ_CHECK_H_
#define POLICY_REUSE_TESTS_FUZZ_FUZZ_CHECK_H_

#include <cstdio>
#include <cstdlib>

#define FUZZ_CHECK(cond)                                                                 \
  do {                                                                                   \
    if (!(cond)) {                                                                       \
      std::fprintf(stderr, "%s:%d: FUZZ_CHECK failed: %s\n", __FILE__, __LINE__, #cond); \
      std::abort();                                                                      \
    }                                                                                    \
  } while (0)

#endif  // POLICY_REUSE_TESTS_FUZZ_FUZZ_CHECK_H_
