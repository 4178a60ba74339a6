#include "cli/local_system.h"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <random>
#include <stdexcept>

namespace cli {

LocalSystem::LocalSystem(const LocalSystemOptions& o) {
  const char* inherited = std::getenv("TUNER_DISCOVERY_TAG");
  if (inherited != nullptr && *inherited != '\0') {
    tag_ = inherited;
  } else {
    std::random_device rd;
    tag_ = "run-" + std::to_string(getpid()) + "-" + std::to_string(rd());
    ::setenv("TUNER_DISCOVERY_TAG", tag_.c_str(), 1);  // the children inherit it
  }
  umask(077);  // the run's directory, store and logs are its user's alone (0700 / 0600)
  log_dir_ = o.log_dir;
  store_path_ = o.store_path;
  made_log_dir_ = log_dir_.empty();
  if (log_dir_.empty()) {
    std::string tmpl = (std::filesystem::temp_directory_path() / "tunectl-run-XXXXXX").string();
    if (mkdtemp(tmpl.data()) == nullptr) {
      throw std::runtime_error("cannot create a private directory in " +
                               std::filesystem::temp_directory_path().string() + ": " + std::strerror(errno));
    }
    log_dir_ = tmpl;
  }
  std::filesystem::create_directories(log_dir_);
  if (store_path_.empty()) store_path_ = log_dir_ + "/jobs.sqlite";
  store_path_ = std::filesystem::absolute(store_path_).string();
  const std::string dir =
      o.bin_dir.empty() ? std::filesystem::read_symlink("/proc/self/exe").parent_path().string() : o.bin_dir;
  const std::string domain = std::to_string(o.domain);
  auto with_profile = [&](std::vector<std::string> a) {
    if (!o.profile.empty()) a.insert(a.end(), {"--profile", o.profile});
    return a;
  };
  try {
    Spawn(with_profile({dir + "/coordinator", "--domain", domain, "--store", store_path_}),
          log_dir_ + "/coordinator.log");
    for (int i = 0; i < o.workers; ++i) {
      Spawn(with_profile({dir + "/worker", "--domain", domain, "--id", "local-" + std::to_string(i), "--threads",
                          std::to_string(o.threads)}),
            log_dir_ + "/worker-" + std::to_string(i) + ".log");
    }
    if (o.dashboard) {
      Spawn(with_profile({dir + "/dashboard", "--domain", domain, "--port", std::to_string(o.dashboard_port)}),
            log_dir_ + "/dashboard.log");
    }
  } catch (...) {
    Stop();  // those already started go as they would at the end (the destructor does not run)
    throw;
  }
}

void LocalSystem::Spawn(const std::vector<std::string>& args, const std::string& log) {
  SpawnOptions so;
  so.log = log;
  so.stop_signal = SIGTERM;
  children_.emplace_back(args, so);
}

void LocalSystem::Stop() {
  for (Child& c : children_) c.Signal(SIGTERM);
  for (Child& c : children_) c.Stop(std::chrono::seconds(5));
  children_.clear();
}

bool LocalSystem::Tidy(bool job_done) {
  Stop();
  if (!job_done || !made_log_dir_) return false;
  std::error_code ec;
  std::filesystem::remove_all(log_dir_, ec);
  return !ec;
}

}  // namespace cli
