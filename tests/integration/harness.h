// Test harness for the service: starts real coordinator and worker processes on a DDS domain of
// the test's own (loopback profile), and computes the in-process reference run of a job.
#pragma once

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "cli/dds_options.h"
#include "cli/process.h"
#include "jobspec/jobspec.h"
#include "optim/run.h"
#include "tuning/tuning_problem.h"

namespace harness {

using namespace std::chrono_literals;

// One started process (cli::Child: posix_spawn, stopped with the test if the test dies), its
// output appended to `log`; SIGKILLed on destruction if still running.
class Proc {
 public:
  Proc(std::vector<std::string> args, const std::string& log) : log_(log), child_(args, Options(log)) {}
  bool running() { return child_.Running(); }
  void Signal(int sig) { child_.Signal(sig); }
  pid_t pid() const { return child_.pid(); }
  // Waits for the process to exit (bounded); returns its exit code, or -1 on timeout/signal.
  int Wait(std::chrono::milliseconds timeout) { return child_.Wait(timeout); }
  std::string Log() const {
    std::ifstream in(log_);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  }

 private:
  static cli::SpawnOptions Options(const std::string& log) {
    cli::SpawnOptions o;
    o.log = log;
    return o;
  }
  std::string log_;
  cli::Child child_;
};

// A private domain and log directory per test.
class System {
 public:
  // The Cyclone profile of every process a System starts: empty, the built-in loopback profile
  // (whatever $CYCLONEDDS_URI says); otherwise that URI (service_bench --secure).
  static std::string& Profile() {
    static std::string uri;
    return uri;
  }
  explicit System(const std::string& name) {
    static int counter = 0;
    std::random_device rd;
    domain_ = 10 + (static_cast<unsigned>(getpid()) * 7u + static_cast<unsigned>(++counter) * 13u + rd() % 5u) % 200u;
    // The domain only spreads the load; what keeps tests apart is a discovery tag no other test
    // can have (this process's pid and a counter), inherited by every process the test starts.
    tag_ = "test-" + std::to_string(getpid()) + "-" + std::to_string(counter);
    ::setenv("TUNER_DISCOVERY_TAG", tag_.c_str(), 1);
    if (Profile().empty()) {
      ::unsetenv("CYCLONEDDS_URI");
    } else {
      ::setenv("CYCLONEDDS_URI", Profile().c_str(), 1);
    }
    cli::ApplyDdsOptions(cli::DdsOptions{});
    dir_ = std::filesystem::path(TUNER_BINARY_DIR) / "test-logs" / (name + "-" + std::to_string(getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    store_ = (dir_ / "jobs.sqlite").string();
  }
  uint32_t domain() const { return domain_; }
  const std::string& tag() const { return tag_; }
  const std::string& store() const { return store_; }

  std::unique_ptr<Proc> Coordinator(std::vector<std::string> extra = {}) {
    std::vector<std::string> args = {Bin("coordinator"), "--domain", std::to_string(domain_), "--store", store_};
    args.insert(args.end(), extra.begin(), extra.end());
    return std::make_unique<Proc>(args, (dir_ / "coordinator.log").string());
  }
  std::unique_ptr<Proc> Worker(const std::string& id, int threads = 1) {
    return std::make_unique<Proc>(std::vector<std::string>{Bin("worker"), "--domain", std::to_string(domain_), "--id", id,
                                                           "--threads", std::to_string(threads)},
                                  (dir_ / ("worker-" + id + ".log")).string());
  }
  std::string Bin(const std::string& name) const { return std::string(TUNER_BINARY_DIR) + "/bin/" + name; }
  std::string LogPath(const std::string& name) const { return (dir_ / name).string(); }

 private:
  uint32_t domain_;
  std::string tag_;
  std::filesystem::path dir_;
  std::string store_;
};

// The in-process run of the optimiser library on the same job and seed.
inline optim::RunResult Reference(const std::string& spec_text) {
  const tuning::TuningJob job = jobspec::ToTuningJob(jobspec::ParseJobText(spec_text, "reference"));
  tuning::TuningProblem problem(job);
  optim::SerialEvaluator ev(problem);
  optim::Optimizer opt(job.optimizer, problem.Lower(), problem.Upper());
  optim::Termination term = job.termination;
  term.wall_clock_s = 0;
  return optim::Run(opt, ev, term);
}

// A repeated field of a record as a vector, to compare it with gtest.
template <class Repeated>
std::vector<double> Vec(const Repeated& r) {
  return std::vector<double>(r.begin(), r.end());
}

inline std::string QuickJob(int population, int generations, double t_final, int seed, const char* algorithm = "dgwoa") {
  std::ostringstream os;
  os << "name: \"test-" << algorithm << "-" << seed << "\"\n"
     << "scenario { trajectory { preset: \"helical\" } t_final_s: " << t_final << " }\n"
     << "optimizer { algorithm: \"" << algorithm << "\" population: " << population
     << " generations: " << generations << " seed: " << seed << " }\n";
  return os.str();
}

}  // namespace harness
