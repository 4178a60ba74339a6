// Command-line options every service executable shares: which DDS domain and which Cyclone
// configuration profile. The loopback profile of deploy/ is built in as the default.
#pragma once

#include <CLI/CLI.hpp>

#include <atomic>
#include <csignal>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <cstdint>
#include <string>

namespace cli {

struct DdsOptions {
  uint32_t domain = 0;
  std::string profile;  // a file, inline XML, or "env" to keep CYCLONEDDS_URI as it is
};

void AddDdsOptions(CLI::App& app, DdsOptions* o);
// Reads the services' environment file (KEY=VALUE lines, '#' comments; $TUNER_ENV_FILE, default
// /etc/tuner/tuner.env) if there is one, and sets each TUNER_* variable it gives that the
// environment does not set already: a client on an installed machine then meets the services'
// domain and profile without --domain and --profile. Call it before AddDdsOptions.
void LoadEnvironmentFile();
// Sets CYCLONEDDS_URI for the chosen profile (before any participant exists).
void ApplyDdsOptions(const DdsOptions& o);
// The built-in loopback profile (deploy/cyclonedds-loopback.xml).
const char* LoopbackProfileXml();

// A service process's stop request. SIGINT and SIGTERM are blocked in every thread and one thread
// takes them with sigwait (so no handler runs in a thread that holds a lock, and no flag is read
// without synchronisation); it sets the flag and calls every registered wake-up at once, so that
// a loop blocked in its wait set returns now instead of at its next timeout.
class Shutdown {
 public:
  const std::atomic<bool>& flag() const { return stop_; }
  // `wake` is called (from the signal thread) when stop is requested; registered until the
  // returned handle goes, which must happen before what `wake` touches goes.
  [[nodiscard]] std::shared_ptr<void> OnStop(std::function<void()> wake);
  // Requests the stop: the flag, then every wake-up (what the signal thread calls).
  void Request();

 private:
  std::atomic<bool> stop_{false};
  std::mutex mu_;
  std::map<int, std::function<void()>> wakes_;
  int next_ = 0;
};

// Runs `serve(shutdown)` until SIGINT or SIGTERM requests the stop; returns 1 (after logging) if it
// threw. Call it before any thread starts: the threads started inside inherit the blocked signals.
int ServeUntilSignalled(const char* program, const std::function<void(Shutdown&)>& serve);

}  // namespace cli
