// The coordinator shell's rules of time, with the time passed in, so that they are unit-tested in
// virtual time (tests/unit/service/shell_rules_test.cc) and the shell itself only reads the clock
// once per turn of its loop:
// - Every: work done at most once an interval (peers looked at, deferred submissions tried
//   again, the worker list published, finished jobs' memory trimmed, results expired);
// - ServedResults: how long a finished job's result stays on the durable result topic.
#pragma once

#include <chrono>
#include <map>
#include <string>
#include <vector>

namespace service {

using ShellClock = std::chrono::steady_clock;

// Due at the first call, then once `interval` has passed since the last time it was due.
class Every {
 public:
  explicit Every(std::chrono::milliseconds interval) : interval_(interval) {}
  bool Due(ShellClock::time_point now);
  // The work was done at `now` out of turn: the next time it is due is an interval later.
  void Restart(ShellClock::time_point now) {
    ever_ = true;
    last_ = now;
  }

 private:
  std::chrono::milliseconds interval_;
  ShellClock::time_point last_{};
  bool ever_ = false;
};

// A finished job's result stays on the result topic for `linger` after it was last written or
// asked for (so that a client that is watching, or comes back, reads it from the topic's history);
// at most `max_served` are held at once, and beyond that the one whose linger ends first goes.
class ServedResults {
 public:
  ServedResults(std::chrono::milliseconds linger, int max_served);
  // The result was written to the topic at `now`.
  void Served(const std::string& job_id, ShellClock::time_point now);
  // A client asked for the result at `now`: true (and its linger starts again) when it is still on
  // the topic, false when it must be read from the store and written again.
  bool Renew(const std::string& job_id, ShellClock::time_point now);
  bool Has(const std::string& job_id) const { return until_.count(job_id) > 0; }
  // The results to take off the topic at `now`: those whose linger has ended, then the ones past
  // the cap, soonest-ending first. They are forgotten here.
  std::vector<std::string> Expire(ShellClock::time_point now);
  size_t size() const { return until_.size(); }

 private:
  std::chrono::milliseconds linger_;
  size_t max_served_;
  std::map<std::string, ShellClock::time_point> until_;
};

}  // namespace service
