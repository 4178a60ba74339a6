#include "cli/dds_options.h"

#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <thread>

#include "cli/loopback_profile.h"
#include "cli/process.h"
#include "transport/bus.h"

namespace cli {
namespace {
volatile std::sig_atomic_t g_stop = 0;
void OnSignal(int) { g_stop = 1; }
}  // namespace

const char* LoopbackProfileXml() { return kLoopbackProfileXml; }

void AddDdsOptions(CLI::App& app, DdsOptions* o) {
  app.set_version_flag("--version", std::string("nlpid-tuner ") + TUNER_VERSION);
  const char* env_domain = std::getenv("TUNER_DOMAIN");
  if (env_domain != nullptr) o->domain = static_cast<uint32_t>(std::strtoul(env_domain, nullptr, 10));
  app.add_option("--domain", o->domain, "DDS domain id (default: $TUNER_DOMAIN or 0)")->check(CLI::Range(0, 230));
  app.add_option("--profile", o->profile,
                 "Cyclone DDS configuration: a file, inline XML, or 'env' to use $CYCLONEDDS_URI "
                 "(default: $CYCLONEDDS_URI if set, else the built-in loopback profile)");
}

void ApplyDdsOptions(const DdsOptions& o) {
  if (o.profile.empty()) {
    transport::ConfigureFromProfile(LoopbackProfileXml(), false);
  } else if (o.profile.find('<') != std::string::npos) {
    transport::ConfigureFromProfile(o.profile, true);
  } else if (o.profile != "env") {
    transport::ConfigureFromProfile("file://" + o.profile, true);
  }
  const char* tag = std::getenv("TUNER_DISCOVERY_TAG");
  if (tag != nullptr && *tag != '\0') {
    try {
      transport::AddDiscoveryTag(tag);
    } catch (const std::invalid_argument& e) {
      std::fprintf(stderr, "TUNER_DISCOVERY_TAG: %s\n", e.what());
      std::exit(2);
    }
  }
}

int ServeUntilSignalled(const char* program, const std::function<void(const std::atomic<bool>&)>& serve) {
  DieWithParent();
  struct sigaction sa {};
  sa.sa_handler = OnSignal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  std::atomic<bool> stop{false};
  // The handler only sets a flag; this thread turns it into the atomic the service loop polls.
  std::thread watcher([&] {
    while (!g_stop && !stop) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    stop = true;
  });
  int rc = 0;
  try {
    serve(stop);
  } catch (const std::exception& e) {
    spdlog::critical("{}: {}", program, e.what());
    rc = 1;
  } catch (...) {
    spdlog::critical("{}: unexpected error", program);
    rc = 1;
  }
  stop = true;
  watcher.join();
  return rc;
}

}  // namespace cli
