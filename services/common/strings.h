// Small string helpers shared by the command-line tools.
#pragma once

#include <sstream>
#include <string>
#include <vector>

namespace common {

// "a,b,,c" -> {"a", "b", "c"}: the items of a comma-separated option, empty ones dropped.
inline std::vector<std::string> SplitList(const std::string& s, char sep = ',') {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string item; std::getline(ss, item, sep);) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

}  // namespace common
