// A one-line terminal progress bar (written to stderr, redrawn in place).
#pragma once

#include <cstdio>
#include <string>

namespace common {

inline void DrawProgress(double fraction, const std::string& label, std::FILE* out = stderr) {
  constexpr int kWidth = 30;
  if (fraction < 0) fraction = 0;
  if (fraction > 1) fraction = 1;
  const int filled = static_cast<int>(fraction * kWidth + 0.5);
  std::string bar(filled, '#');
  bar.append(kWidth - filled, '-');
  std::fprintf(out, "\r[%s] %5.1f%% %s\x1b[K", bar.c_str(), 100 * fraction, label.c_str());
  std::fflush(out);
}

inline void EndProgress(std::FILE* out = stderr) {
  std::fprintf(out, "\n");
  std::fflush(out);
}

}  // namespace common
