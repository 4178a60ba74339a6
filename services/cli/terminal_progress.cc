#include "cli/terminal_progress.h"

#include <sys/ioctl.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>

namespace cli {

TerminalProgress::TerminalProgress(std::FILE* out, bool is_terminal, int width, int step_pct)
    : out_(out), terminal_(is_terminal), width_(std::max(20, width)), step_pct_(std::clamp(step_pct, 1, 100)) {}

TerminalProgress TerminalProgress::ForStderr(int step_pct) {
  const bool tty = isatty(fileno(stderr)) == 1;
  int width = 80;
  winsize ws{};
  if (tty && ioctl(fileno(stderr), TIOCGWINSZ, &ws) == 0 && ws.ws_col > 0) {
    width = ws.ws_col;
  } else if (const char* c = std::getenv("COLUMNS")) {
    width = std::max(20, std::atoi(c));
  }
  return TerminalProgress(stderr, tty, width, step_pct);
}

void TerminalProgress::Update(double fraction, const std::string& label) {
  fraction = std::clamp(fraction, 0.0, 1.0);
  fraction_ = fraction;
  label_ = label;
  char pct[16];
  std::snprintf(pct, sizeof pct, "%5.1f%%", 100 * fraction);
  // Follow a resized terminal.
  winsize ws{};
  if (terminal_ && ioctl(fileno(out_), TIOCGWINSZ, &ws) == 0 && ws.ws_col > 0) width_ = std::max(20, static_cast<int>(ws.ws_col));
  if (!terminal_) {
    const int step = static_cast<int>(100 * fraction + 1e-9) / step_pct_;
    if (step == last_step_) return;
    last_step_ = step;
    std::fprintf(out_, "%s %s\n", pct, label.c_str());
    std::fflush(out_);
    ++draws_;
    return;
  }
  // The bar takes what the label leaves, between 10 and 40 columns; the line never reaches the
  // last column, so the terminal does not wrap it.
  const int avail = width_ - 1;
  const int fixed = 2 + 1 + 6 + 1;  // brackets, space, percentage, space
  int bar = std::clamp(avail - fixed - static_cast<int>(label.size()), 10, 40);
  std::string text = label;
  if (fixed + bar + static_cast<int>(text.size()) > avail) {
    bar = std::max(0, std::min(bar, avail - fixed - 10));
    const int room = std::max(0, avail - fixed - bar);
    if (static_cast<int>(text.size()) > room) text = text.substr(0, room);
  }
  const int filled = static_cast<int>(fraction * bar + 0.5);
  std::string line;
  if (bar > 0) line = "[" + std::string(filled, '#') + std::string(bar - filled, '-') + "] ";
  line += std::string(pct) + " " + text;
  if (line == last_line_) return;
  last_line_ = line;
  std::fprintf(out_, "\r%s\x1b[K", line.c_str());
  std::fflush(out_);
  open_ = true;
  ++draws_;
}

void TerminalProgress::Update(double fraction, const std::vector<std::string>& parts, const std::string& status) {
  std::string label;
  winsize ws{};
  if (terminal_ && ioctl(fileno(out_), TIOCGWINSZ, &ws) == 0 && ws.ws_col > 0) width_ = std::max(20, static_cast<int>(ws.ws_col));
  if (!terminal_) {
    for (const auto& p : parts) label += (label.empty() ? "" : "  ") + p;
    if (status != last_status_) {
      last_status_ = status;
      last_step_ = -1;  // print this one whatever the percentage
    }
    Update(fraction, label);
    return;
  }
  const int room = width_ - 1 - (2 + 1 + 6 + 1) - 10;  // what the shortest bar leaves
  for (const auto& p : parts) {
    const std::string next = label + (label.empty() ? "" : "  ") + p;
    if (static_cast<int>(next.size()) > room && !label.empty()) break;
    label = next;
  }
  Update(fraction, label);
}

void TerminalProgress::Finish() {
  if (terminal_) {
    if (open_) std::fprintf(out_, "\n");
    open_ = false;
  } else if (last_step_ != static_cast<int>(100 * fraction_ + 1e-9) / step_pct_ || last_step_ < 0) {
    char pct[16];
    std::snprintf(pct, sizeof pct, "%5.1f%%", 100 * fraction_);
    std::fprintf(out_, "%s %s\n", pct, label_.c_str());
  }
  std::fflush(out_);
}

}  // namespace cli
