// Always-on checks of internal invariants: a broken one is a bug, not an input error, so the
// process stops at once with where and what, instead of going on with corrupted state. User
// errors stay std::invalid_argument exceptions naming the field and the value.
#pragma once

#include <cstdio>
#include <cstdlib>

#define TUNER_CHECK(cond, what)                                                                  \
  do {                                                                                           \
    if (!(cond)) {                                                                               \
      std::fprintf(stderr, "internal error at %s:%d: %s (%s)\n", __FILE__, __LINE__, what, #cond); \
      std::abort();                                                                              \
    }                                                                                            \
  } while (0)
