// The coordinator's durable job store: one SQLite file. Every job is recorded when it arrives
// (accepted or rejected), checkpointed after every generation (the optimiser state and the
// history, as tuner.v1 protobuf bytes) and closed with its result, so a restarted coordinator
// resumes unfinished jobs exactly where their last generation ended. SQLite gives atomic,
// crash-safe updates of a single file without a server (WAL journal, synchronous=NORMAL).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

struct sqlite3;

namespace store {

struct StoredJob {
  std::string job_id, client_id, spec_text;
  int state = 0;
  std::string message;
  std::string checkpoint;  // tuner.v1.OptimizerState
  std::string history;     // tuner.v1.History
  std::string result;      // tuner.v1.JobRecord
  double elapsed_s = 0;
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
              int state, const std::string& message);
  void SetState(const std::string& job_id, int state, const std::string& message);
  void Checkpoint(const std::string& job_id, const std::string& optimizer_state, const std::string& history,
                  double elapsed_s);
  void Finish(const std::string& job_id, int state, const std::string& message, const std::string& result,
              double elapsed_s);
  std::vector<StoredJob> LoadAll() const;

 private:
  void Exec(const std::string& sql);
  sqlite3* db_ = nullptr;
};

}  // namespace store
