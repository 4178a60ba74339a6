// Command-line options every service executable shares: which DDS domain and which Cyclone
// configuration profile. The loopback profile of deploy/ is built in as the default.
#pragma once

#include <CLI/CLI.hpp>

#include <csignal>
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

// SIGINT and SIGTERM set the returned flag.
volatile std::sig_atomic_t* InstallStopSignals();

}  // namespace cli
