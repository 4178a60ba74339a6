// The coordinator's durable job store: one SQLite file. Every job is recorded when it arrives
// (accepted or rejected), checkpointed between generations (the optimiser state, and the records
// of the generations since the last checkpoint, as tuner.v1 protobuf bytes) and closed with its
// result, so a restarted coordinator resumes unfinished jobs at their last checkpoint. SQLite gives
// atomic, crash-safe updates of a single file without a server (WAL journal, synchronous=NORMAL).
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "common/task_queue.h"
#include "service.pb.h"

struct sqlite3;

namespace store {

struct StoredJob {
  std::string job_id, client_id, spec_text;
  tuner::v1::Job::State state = tuner::v1::Job::QUEUED;  // an INTEGER column of the file
  std::string message;
  std::string checkpoint;  // tuner.v1.OptimizerState
  int checkpoint_generation = 0;
  std::vector<std::string> generations;  // tuner.v1.GenerationRecord, up to the checkpoint
  std::string result;      // tuner.v1.JobRecord
  double elapsed_s = 0;
  int64_t created_unix_ms = 0, updated_unix_ms = 0;  // when inserted, and last written
};

class JobStore {
 public:
  // Opens or creates the file; throws std::runtime_error with SQLite's message on failure.
  explicit JobStore(const std::string& path);
  ~JobStore();
  JobStore(const JobStore&) = delete;
  JobStore& operator=(const JobStore&) = delete;

  // Records a new job; returns false when the id is already known (a duplicate submission).
  bool Insert(const std::string& job_id, const std::string& client_id, const std::string& spec_text,
              tuner::v1::Job::State state, const std::string& message);
  bool Contains(const std::string& job_id) const;
  void SetState(const std::string& job_id, tuner::v1::Job::State state, const std::string& message);
  // The state after `generation` and the records of the generations up to it since the last
  // checkpoint (the last one is `generation`'s), in one transaction.
  void Checkpoint(const std::string& job_id, int generation, const std::string& optimizer_state,
                  const std::vector<std::string>& records, double elapsed_s);
  void Finish(const std::string& job_id, tuner::v1::Job::State state, const std::string& message,
              const std::string& result, double elapsed_s);
  // Every job, in arrival order, one at a time (without its generation records): a store of many
  // finished jobs is scanned without holding them all. `fn` must not call back into the store.
  void ForEach(const std::function<void(StoredJob&)>& fn) const;
  // One job without its generation records; nullopt if the id is unknown.
  std::optional<StoredJob> Load(const std::string& job_id) const;
  // A job's generation records up to and including `up_to`, in order.
  std::vector<std::string> Generations(const std::string& job_id, int up_to) const;
  // Every job with its generation records up to its checkpoint.
  std::vector<StoredJob> LoadAll() const;

 private:
  void Exec(const std::string& sql);
  sqlite3* db_ = nullptr;
  mutable std::mutex mu_;  // one statement at a time (the write-behind thread shares the connection)
};

// Runs store writes on a thread of their own, in order, so that a generation's checkpoint does
// not hold up the next one. A crash can lose the last few queued checkpoints; the job then
// resumes from an earlier generation and, being deterministic, reaches the same result.
// A write that fails (a full or failing disk) is kept and retried, in order, every
// `retry_interval` until it succeeds; meanwhile Failing() is true, so the owner can stop making
// new work that would need the store.
class WriteBehind {
 public:
  // `on_error` receives the message of a write that failed (the previous checkpoint stays).
  WriteBehind(JobStore& store, std::function<void(const std::string&)> on_error,
              std::chrono::milliseconds retry_interval = std::chrono::milliseconds(500));
  ~WriteBehind();  // drains the queue (a write that still fails then is given up, with on_error)
  void Post(std::function<void(JobStore&)> write);
  void Flush();  // waits until the queue is empty: every write so far has succeeded
  bool FlushFor(std::chrono::milliseconds timeout);  // the same, for at most `timeout`
  bool Failing() const { return failing_.load(); }
  std::string LastError() const;

 private:
  // One write, retried every retry_interval until it succeeds or the queue shuts down.
  void Write(std::function<void(JobStore&)>& write);
  JobStore& store_;
  std::function<void(const std::string&)> on_error_;
  std::chrono::milliseconds retry_interval_;
  mutable std::mutex mu_;
  std::condition_variable stop_cv_;
  bool stop_ = false;
  std::atomic<bool> failing_{false};
  std::string last_error_;  // guarded by mu_
  common::TaskQueue<std::function<void(JobStore&)>> writes_;  // one thread: in order; last member
};

}  // namespace store
