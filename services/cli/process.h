// Child processes of the service's tools (tunectl's local system, the integration tests and the
// benchmarks), started with posix_spawn and owned by an object: nothing runs in the child between
// fork and exec but the spawn's file actions, so a threaded parent (DDS, thread pools) never
// allocates or takes a lock in a half-copied process, and no child outlives its owner.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <csignal>
#include <string>
#include <vector>

namespace cli {

struct SpawnOptions {
  // The child's stdout and stderr: appended to this file, or (output_fd >= 0) onto that
  // descriptor (a pipe's write end, a pseudo-terminal's slave), or else this process's own.
  std::string log;
  int output_fd = -1;
  // With output_fd a terminal: the child gets a session of its own and reads from it too.
  bool terminal = false;
  // The child stops with SIGTERM when this process dies (see DieWithParent).
  bool die_with_parent = true;
  // What the destructor sends a child that is still running.
  int stop_signal = SIGKILL;
};

class Child {
 public:
  Child() = default;
  // argv[0] is the program's path. Throws std::runtime_error naming it when it cannot be started.
  explicit Child(const std::vector<std::string>& argv, const SpawnOptions& options = {});
  ~Child();
  Child(Child&& other) noexcept;
  Child& operator=(Child&& other) noexcept;
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

  pid_t pid() const { return pid_; }
  bool Running();
  void Signal(int sig);
  // Waits up to `timeout` for the child to exit: its exit code, or -1 if it is still running or
  // was ended by a signal.
  int Wait(std::chrono::milliseconds timeout);
  // SIGTERM, then up to `grace` for it to exit, then SIGKILL; the exit code, or -1 if killed.
  int Stop(std::chrono::milliseconds grace);

 private:
  void Reap(int options);
  pid_t pid_ = -1;
  bool exited_ = false;
  int status_ = 0;
  int stop_signal_ = SIGKILL;
};

// In a program started by Child with die_with_parent: asks the kernel for SIGTERM when the parent
// that started it dies, and exits at once if that parent is already gone (the request would come
// too late). Does nothing otherwise. Call it first in main, before any thread starts.
void DieWithParent();

}  // namespace cli
