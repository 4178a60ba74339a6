// The last line of defence of every tool's main: what its body throws becomes one line on stderr
// and an exit code, never an abort with a core dump or a stack of text.
#pragma once

#include <cstdio>
#include <exception>
#include <stdexcept>

namespace common {

// Runs `body` (returning the exit code) with everything it throws turned into one line on stderr
// ("tool: what") and an exit code: 2 for std::invalid_argument (a bad command line, file or
// value), `failure` for anything else.
template <class Body>
int Guarded(const char* tool, Body&& body, int failure = 1) {
  try {
    return body();
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "%s: %s\n", tool, e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", tool, e.what());
    return failure;
  } catch (...) {
    std::fprintf(stderr, "%s: unexpected error\n", tool);
    return failure;
  }
}

}  // namespace common
