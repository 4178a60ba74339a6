// Small string helpers shared by the command-line tools and the service.
#pragma once

#include <unistd.h>

#include <cctype>
#include <sstream>
#include <stdexcept>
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

// A name that goes into a DDS partition or configuration (a worker id, a discovery tag): letters,
// digits, '-', '_' and '.' only, since permissions match partitions as patterns and the tag is
// spliced into XML. Throws std::invalid_argument naming `what` and the value.
inline void RequirePlainName(const std::string& what, const std::string& value) {
  for (char c : value) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_' && c != '.') {
      throw std::invalid_argument(what + " '" + value + "': use letters, digits, '-', '_' and '.' only");
    }
  }
}

// This machine's host name; "unknown" when it has none.
inline std::string HostName() {
  char buf[256] = {0};
  return gethostname(buf, sizeof buf - 1) == 0 ? std::string(buf) : std::string("unknown");
}

}  // namespace common
