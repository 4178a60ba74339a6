// A worker: advertises itself and the fingerprint of its scoring build, learns job
// specifications (including those published before it started), scores the requests sent to its
// partition on a pool of threads through tuning::TuningProblem::EvaluateBatch (the function the
// in-process runner calls), and replies with each candidate's score and the request's timing.
#pragma once

#include <atomic>
#include <chrono>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "common/task_queue.h"
#include "jobspec/jobspec.h"
#include "transport/bus.h"
#include "tuning/tuning_problem.h"

namespace service {

struct WorkerOptions {
  uint32_t domain_id = 0;
  std::string worker_id;  // default: host-pid
  int threads = 1;
  int capacity = 0;       // concurrent requests accepted; default 2 x threads
  // How long a request may wait for its job's specification to arrive.
  std::chrono::milliseconds spec_wait{10000};
  // Announced instead of tuning::BuildFingerprint(), to see how a coordinator treats a worker of
  // another build (tests only; the worker still scores with its own code).
  std::string pretend_build;
  // The most memory of prepared tables one job may take on this worker (jobspec::JobLimits).
  uint64_t max_table_bytes = jobspec::JobLimits{}.max_table_bytes;
};

class Worker {
 public:
  explicit Worker(const WorkerOptions& options);
  ~Worker();
  // Serves until `stop`; then hands back queued requests, finishes running ones and leaves.
  void Run(const std::atomic<bool>& stop);
  // Wakes Run's wait from another thread (a stop request), so that it stops now. Thread-safe.
  void Wake() { wake_.Trigger(); }
  const std::string& id() const { return options_.worker_id; }

 private:
  using JobEntry = tuning::TuningProblem;
  struct Pending {
    tuner::v1::EvalRequest req;
    std::chrono::steady_clock::time_point arrived;
  };

  void HandleSpecs();
  void HandleRequests();
  void Evaluate(const tuner::v1::EvalRequest& req, std::shared_ptr<const JobEntry> job);
  tuner::v1::EvalResult ReplyTo(const tuner::v1::EvalRequest& req, tuner::v1::EvalResult::Status status) const;
  void Reply(tuner::v1::EvalResult&& m);

  WorkerOptions options_;
  transport::Domain domain_;
  transport::Writer<tuner::v1::WorkerInfo> info_;
  transport::Reader<tuner::v1::JobSpecRecord> specs_;
  transport::Reader<tuner::v1::EvalRequest> requests_;
  transport::Writer<tuner::v1::EvalResult> results_;
  transport::WaitSet waitset_;
  transport::Guard wake_;  // triggered by Wake(): the stop request reaches the wait at once

  std::map<std::string, std::shared_ptr<const JobEntry>> jobs_;
  std::map<std::string, std::string> rejected_specs_;  // job id -> why the spec was unusable
  std::vector<Pending> waiting_for_spec_;

  std::mutex write_mu_;
  std::optional<std::chrono::steady_clock::time_point> unmatched_since_;  // guarded by write_mu_
  // The requests being scored, on options_.threads threads; closed when the worker shuts down.
  // Last, so that its threads end before anything they use goes.
  using Task = std::pair<tuner::v1::EvalRequest, std::shared_ptr<const JobEntry>>;
  common::TaskQueue<Task> tasks_;
};

}  // namespace service
