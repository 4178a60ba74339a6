#include "cli/dds_options.h"

#include <pthread.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <thread>

#include "cli/loopback_profile.h"
#include "cli/process.h"
#include "transport/bus.h"

namespace cli {
const char* LoopbackProfileXml() { return kLoopbackProfileXml; }

void AddDdsOptions(CLI::App& app, DdsOptions* o) {
  app.set_version_flag("--version", std::string("nlpid-tuner ") + TUNER_VERSION);
  const char* env_domain = std::getenv("TUNER_DOMAIN");
  if (env_domain != nullptr) o->domain = static_cast<uint32_t>(std::strtoul(env_domain, nullptr, 10));
  app.add_option("--domain", o->domain, "DDS domain id (default: $TUNER_DOMAIN or 0)")->check(CLI::Range(0, 230));
  const char* env_profile = std::getenv("TUNER_PROFILE");
  if (env_profile != nullptr) o->profile = env_profile;
  app.add_option("--profile", o->profile,
                 "Cyclone DDS configuration: a file, inline XML, or 'env' to use $CYCLONEDDS_URI "
                 "(default: $TUNER_PROFILE, else $CYCLONEDDS_URI if set, else the built-in loopback profile)");
}

void LoadEnvironmentFile() {
  const char* given = std::getenv("TUNER_ENV_FILE");
  const std::string path = given != nullptr && *given != '\0' ? given : "/etc/tuner/tuner.env";
  std::FILE* f = std::fopen(path.c_str(), "r");
  if (f == nullptr) return;  // not installed here: nothing to read
  char buf[4096];
  while (std::fgets(buf, sizeof buf, f) != nullptr) {
    std::string line(buf);
    while (!line.empty() && (line.back() == '\n' || line.back() == '\r' || line.back() == ' ')) line.pop_back();
    const size_t start = line.find_first_not_of(" \t");
    if (start == std::string::npos || line[start] == '#') continue;
    const size_t eq = line.find('=', start);
    if (eq == std::string::npos) continue;
    const std::string key = line.substr(start, eq - start);
    std::string value = line.substr(eq + 1);
    if (value.size() >= 2 && (value.front() == '"' || value.front() == '\'') && value.back() == value.front()) {
      value = value.substr(1, value.size() - 2);
    }
    if (key.rfind("TUNER_", 0) == 0) setenv(key.c_str(), value.c_str(), 0);
  }
  std::fclose(f);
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

std::shared_ptr<void> Shutdown::OnStop(std::function<void()> wake) {
  std::lock_guard<std::mutex> lock(mu_);
  const int id = next_++;
  wakes_[id] = std::move(wake);
  if (stop_) wakes_[id]();  // asked to stop before it registered: wake it now
  return std::shared_ptr<void>(nullptr, [this, id](void*) {
    std::lock_guard<std::mutex> lock(mu_);
    wakes_.erase(id);
  });
}

void Shutdown::Request() {
  std::lock_guard<std::mutex> lock(mu_);
  stop_ = true;
  for (auto& [id, wake] : wakes_) wake();
}

int ServeUntilSignalled(const char* program, const std::function<void(Shutdown&)>& serve) {
  DieWithParent();
  // SIGUSR1 only ends the signal thread when the service returns by itself.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGUSR1);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  Shutdown shutdown;
  std::atomic<bool> served{false};
  std::thread taker([&] {
    for (;;) {
      int sig = 0;
      if (sigwait(&signals, &sig) != 0) continue;
      if (served) return;
      if (sig == SIGINT || sig == SIGTERM) {
        spdlog::info("{}: {} received, stopping", program, sig == SIGINT ? "SIGINT" : "SIGTERM");
        shutdown.Request();
        return;
      }
    }
  });
  int rc = 0;
  try {
    serve(shutdown);
  } catch (const std::exception& e) {
    spdlog::critical("{}: {}", program, e.what());
    rc = 1;
  } catch (...) {
    spdlog::critical("{}: unexpected error", program);
    rc = 1;
  }
  served = true;
  pthread_kill(taker.native_handle(), SIGUSR1);
  taker.join();
  return rc;
}

}  // namespace cli
