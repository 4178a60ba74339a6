#include "cli/process.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <thread>

extern char** environ;

namespace cli {
namespace {

constexpr char kParentVar[] = "TUNER_PARENT_PID";

// posix_spawn's attribute and file-action objects, destroyed on every path.
struct SpawnPlan {
  posix_spawn_file_actions_t actions;
  posix_spawnattr_t attr;
  SpawnPlan() {
    posix_spawn_file_actions_init(&actions);
    posix_spawnattr_init(&attr);
  }
  ~SpawnPlan() {
    posix_spawn_file_actions_destroy(&actions);
    posix_spawnattr_destroy(&attr);
  }
};

}  // namespace

Child::Child(const std::vector<std::string>& args, const SpawnOptions& options) : stop_signal_(options.stop_signal) {
  if (args.empty()) throw std::invalid_argument("Child: no program to start");
  SpawnPlan plan;
  if (!options.log.empty()) {
    posix_spawn_file_actions_addopen(&plan.actions, 1, options.log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    posix_spawn_file_actions_adddup2(&plan.actions, 1, 2);
  } else if (options.output_fd >= 0) {
    if (options.terminal) posix_spawn_file_actions_adddup2(&plan.actions, options.output_fd, 0);
    posix_spawn_file_actions_adddup2(&plan.actions, options.output_fd, 1);
    posix_spawn_file_actions_adddup2(&plan.actions, options.output_fd, 2);
  }
  // The child starts with default signal handling and nothing blocked, whatever this thread has
  // (a service blocks SIGINT and SIGTERM for its signal thread).
  sigset_t none, all;
  sigemptyset(&none);
  sigfillset(&all);
  posix_spawnattr_setsigmask(&plan.attr, &none);
  posix_spawnattr_setsigdefault(&plan.attr, &all);
  short flags = POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF;
  if (options.terminal) flags |= POSIX_SPAWN_SETSID;
  posix_spawnattr_setflags(&plan.attr, flags);

  // Everything the child needs is built here, in the parent.
  std::vector<std::string> env_strings;
  for (char** e = environ; *e != nullptr; ++e) {
    if (std::strncmp(*e, kParentVar, sizeof kParentVar - 1) != 0 || (*e)[sizeof kParentVar - 1] != '=') {
      env_strings.emplace_back(*e);
    }
  }
  if (options.die_with_parent) env_strings.push_back(std::string(kParentVar) + "=" + std::to_string(getpid()));
  std::vector<char*> envp, argv;
  for (auto& e : env_strings) envp.push_back(e.data());
  envp.push_back(nullptr);
  std::vector<std::string> arg_copy = args;
  for (auto& a : arg_copy) argv.push_back(a.data());
  argv.push_back(nullptr);
  const int rc = posix_spawn(&pid_, argv[0], &plan.actions, &plan.attr, argv.data(), envp.data());
  if (rc != 0) {
    pid_ = -1;
    throw std::runtime_error("cannot start " + args[0] + ": " + std::strerror(rc));
  }
}

Child::~Child() {
  if (pid_ > 0 && Running()) {
    kill(pid_, stop_signal_);
    Reap(0);
  }
}

Child::Child(Child&& o) noexcept
    : pid_(o.pid_), exited_(o.exited_), status_(o.status_), stop_signal_(o.stop_signal_) {
  o.pid_ = -1;
}

Child& Child::operator=(Child&& o) noexcept {
  if (this != &o) {
    Child gone(std::move(*this));
    pid_ = o.pid_;
    exited_ = o.exited_;
    status_ = o.status_;
    stop_signal_ = o.stop_signal_;
    o.pid_ = -1;
  }
  return *this;
}

void Child::Reap(int options) {
  if (pid_ <= 0 || exited_) return;
  int st = 0;
  pid_t r;
  do {
    r = waitpid(pid_, &st, options);
  } while (r < 0 && errno == EINTR);
  if (r == pid_ || (r < 0 && errno == ECHILD)) {
    exited_ = true;
    status_ = r == pid_ ? st : 0;
  }
}

bool Child::Running() {
  Reap(WNOHANG);
  return pid_ > 0 && !exited_;
}

void Child::Signal(int sig) {
  if (Running()) kill(pid_, sig);
}

int Child::Wait(std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (Running()) {
    if (std::chrono::steady_clock::now() >= end) return -1;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return pid_ > 0 && WIFEXITED(status_) ? WEXITSTATUS(status_) : -1;
}

int Child::Stop(std::chrono::milliseconds grace) {
  Signal(SIGTERM);
  const int code = Wait(grace);
  if (Running()) {
    kill(pid_, SIGKILL);
    Reap(0);
    return -1;
  }
  return code;
}

void DieWithParent() {
  const char* v = std::getenv(kParentVar);
  if (v == nullptr) return;
  const long parent = std::strtol(v, nullptr, 10);
  unsetenv(kParentVar);  // not for what this program starts in turn
  if (parent <= 0) return;
  prctl(PR_SET_PDEATHSIG, SIGTERM);
  if (getppid() != static_cast<pid_t>(parent)) _exit(1);  // the parent died before the request
}

}  // namespace cli
