// Helpers shared by the unit tests.
#pragma once

#include <stdexcept>
#include <string>

namespace testutil {

// The message of the std::invalid_argument that f throws, or "" when it throws none.
template <class F>
std::string ErrorOf(F&& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

}  // namespace testutil
