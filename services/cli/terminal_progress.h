// Progress output that suits where it goes: on a terminal, one line redrawn in place, fitted to
// the terminal's width and redrawn only when its text changes; elsewhere (a log, CI) one plain
// line each time another `step_pct` percent is done, without control codes.
#pragma once

#include <cstdio>
#include <string>
#include <vector>

namespace cli {

class TerminalProgress {
 public:
  TerminalProgress(std::FILE* out, bool is_terminal, int width, int step_pct = 10);
  // For stderr: a terminal when isatty says so; the width from the terminal, else $COLUMNS, else 80.
  static TerminalProgress ForStderr(int step_pct = 10);

  // fraction in [0, 1]; `label` is appended after the bar (shortened to fit on a terminal).
  void Update(double fraction, const std::string& label);
  // The label in parts, most important first: on a narrow terminal the last parts that do not fit
  // are left out instead of cutting the line anywhere. Without a terminal a change of `status`
  // (e.g. the job's state) prints a line at once, between the percentage steps.
  void Update(double fraction, const std::vector<std::string>& parts, const std::string& status = "");
  // Ends the line on a terminal; in plain mode prints the last state if it was not printed yet.
  void Finish();
  bool is_terminal() const { return terminal_; }
  int draws() const { return draws_; }

 private:
  std::FILE* out_;
  bool terminal_;
  int width_, step_pct_;
  std::string last_line_;
  int last_step_ = -1;
  std::string last_status_;
  int draws_ = 0;
  double fraction_ = 0;
  std::string label_;
  bool open_ = false;
};

}  // namespace cli
