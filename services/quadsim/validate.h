// The one way the simulation library reports invalid input: std::invalid_argument with the field
// and the value.
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>

namespace quadsim {

[[noreturn]] inline void FailField(const std::string& field, const std::string& what, double value) {
  std::ostringstream os;
  os << field << " " << what << ", got " << value;
  throw std::invalid_argument(os.str());
}

}  // namespace quadsim
