// Command-line options every service executable shares: which DDS domain and which Cyclone
// configuration profile. The loopback profile of deploy/ is built in as the default.
#pragma once

#include <CLI/CLI.hpp>

#include <atomic>
#include <csignal>
#include <functional>
#include <cstdint>
#include <string>

namespace cli {

struct DdsOptions {
  uint32_t domain = 0;
  std::string profile;  // a file, inline XML, or "env" to keep CYCLONEDDS_URI as it is
};

void AddDdsOptions(CLI::App& app, DdsOptions* o);
// Sets CYCLONEDDS_URI for the chosen profile (before any participant exists).
void ApplyDdsOptions(const DdsOptions& o);
// The built-in loopback profile (deploy/cyclonedds-loopback.xml).
const char* LoopbackProfileXml();

// Runs `serve(stop)` until SIGINT or SIGTERM sets `stop`; returns 1 (after logging) if it threw.
int ServeUntilSignalled(const char* program, const std::function<void(const std::atomic<bool>&)>& serve);

}  // namespace cli
