#include "service/shell_rules.h"

#include <algorithm>

namespace service {

bool Every::Due(ShellClock::time_point now) {
  if (ever_ && now - last_ < interval_) return false;
  ever_ = true;
  last_ = now;
  return true;
}

ServedResults::ServedResults(std::chrono::milliseconds linger, int max_served)
    : linger_(linger), max_served_(static_cast<size_t>(std::max(1, max_served))) {}

void ServedResults::Served(const std::string& job_id, ShellClock::time_point now) { until_[job_id] = now + linger_; }

bool ServedResults::Renew(const std::string& job_id, ShellClock::time_point now) {
  auto it = until_.find(job_id);
  if (it == until_.end()) return false;
  it->second = now + linger_;
  return true;
}

std::vector<std::string> ServedResults::Expire(ShellClock::time_point now) {
  std::vector<std::string> gone;
  for (auto it = until_.begin(); it != until_.end();) {
    if (it->second <= now) {
      gone.push_back(it->first);
      it = until_.erase(it);
    } else {
      ++it;
    }
  }
  while (until_.size() > max_served_) {
    auto first = std::min_element(until_.begin(), until_.end(), [](const auto& a, const auto& b) { return a.second < b.second; });
    gone.push_back(first->first);
    until_.erase(first);
  }
  return gone;
}

}  // namespace service
