// The service on this machine for one `tunectl run`: a coordinator, local workers and, on request,
// the dashboard, each a child process (process.h) with its own log, in a world of their own: a
// discovery tag no other run shares, and a private directory (0700, a name no one can guess or
// take first) for the logs, and the store unless one is given. They stop together: SIGTERM to all
// (a worker hands back what it has not started, the coordinator flushes its store), then up to
// 5 s each.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "cli/process.h"

namespace cli {

struct LocalSystemOptions {
  std::string bin_dir;  // where coordinator, worker and dashboard are; empty: beside this program
  uint32_t domain = 0;
  std::string profile;   // --profile for every child (empty: none)
  int workers = 2, threads = 1;
  std::string log_dir;     // empty: a new private directory
  std::string store_path;  // empty: jobs.sqlite in the log directory
  bool dashboard = false;
  int dashboard_port = 8080;
};

class LocalSystem {
 public:
  // Starts every process; throws std::runtime_error when a directory or a process cannot be made
  // (those started by then are stopped). Sets TUNER_DISCOVERY_TAG (inherited by the children)
  // unless it is set and not empty, and this process's umask to 077, so that the run's files,
  // and those the caller writes afterwards, are its user's alone.
  explicit LocalSystem(const LocalSystemOptions& options);
  ~LocalSystem() { Stop(); }
  LocalSystem(const LocalSystem&) = delete;
  LocalSystem& operator=(const LocalSystem&) = delete;

  void Stop();
  // Stops, and with `job_done` removes the logs' directory if it was made here (with the store in
  // it when none was given): a job that ended well needs none of it. Returns whether it did.
  bool Tidy(bool job_done);
  const std::string& log_dir() const { return log_dir_; }
  const std::string& store_path() const { return store_path_; }  // absolute
  const std::string& discovery_tag() const { return tag_; }

 private:
  void Spawn(const std::vector<std::string>& args, const std::string& log);
  std::vector<Child> children_;
  std::string log_dir_, store_path_, tag_;
  bool made_log_dir_ = false;
};

}  // namespace cli
