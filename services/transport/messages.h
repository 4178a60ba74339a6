// The service's messages as plain C++ values, one per DDS topic of idl/tuning.idl. Nothing here
// depends on DDS: the transport library converts them to and from the idlc-generated types.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace transport {

struct JobSubmitMsg {
  std::string job_id, client_id, spec_text;
};

enum class JobCommand : int32_t { kCancel = 1 };
struct JobControlMsg {
  std::string job_id;
  JobCommand command = JobCommand::kCancel;
};

struct ResultRequestMsg {
  std::string job_id, client_id;
};

enum class JobState : int32_t {
  kQueued = 0,
  kWaitingForWorkers = 1,
  kRunning = 2,
  kDone = 3,
  kRejected = 4,
  kCancelled = 5,
  kFailed = 6,
  // Never published: a client's view of a job whose coordinator it can no longer reach (the
  // coordinator's lease expired or it left). The next status from the coordinator replaces it.
  kCoordinatorLost = 7,
  // The coordinator cannot write its store (a full or failing disk): it accepts no job and starts
  // no generation until it can; the job's own state comes back with the next status.
  kPaused = 8,
};
const char* JobStateName(JobState s);
inline bool IsTerminal(JobState s) {
  return s == JobState::kDone || s == JobState::kRejected || s == JobState::kCancelled || s == JobState::kFailed;
}

struct JobStatusMsg {
  std::string job_id, name;
  JobState state = JobState::kQueued;
  std::string message;
  uint32_t generation = 0, generations = 0;
  uint64_t evaluations = 0;
  double best_f = 0, elapsed_s = 0, evals_per_s = 0;
  std::string algorithm;
  int64_t submitted_unix_ms = 0, finished_unix_ms = 0;  // 0: not known / not finished
};

struct JobSpecMsg {
  std::string job_id;
  std::string spec;         // binary tuner.v1.JobSpec
  std::string fingerprint;  // of the job as the coordinator resolved it (tuning::JobFingerprint)
};

struct EvalRequestMsg {
  std::string worker_id;
  uint64_t request_id = 0;
  std::string job_id;
  uint32_t generation = 0, attempt = 0;
  std::vector<uint32_t> index;
  std::vector<double> x;  // the free vectors of the candidates, one after the other
};

// What the optimiser is told about one candidate (optim::Evaluation).
struct CandidateScoreMsg {
  double f = 0, violation = 0;
  int32_t status = 0;  // optim::EvalStatus
};

enum class EvalStatusCode : int32_t { kOk = 0, kFailed = 1, kHandedBack = 2 };
struct EvalResultMsg {
  std::string worker_id;
  uint64_t request_id = 0;
  std::string job_id;
  uint32_t generation = 0;
  EvalStatusCode status = EvalStatusCode::kOk;
  std::string error;
  std::vector<uint32_t> index;
  std::vector<CandidateScoreMsg> scores;  // one per index
  double eval_seconds = 0;
};

struct ProgressMsg {
  std::string job_id;
  uint32_t generation = 0, generations = 0;
  double best_f = 0;
  bool best_feasible = false;
  double mean_f = 0, std_f = 0;
  uint32_t infeasible = 0;
  std::vector<double> best_x, box_lower, box_upper;
  uint64_t evaluations = 0;
  double elapsed_s = 0, evals_per_s = 0;
};

struct GenerationRecordMsg {
  uint32_t generation = 0;
  double best_f = 0, mean_f = 0, std_f = 0;
  uint64_t evaluations = 0;
  double elapsed_s = 0;
  uint32_t infeasible = 0;
};

struct JobResultMsg {
  std::string job_id, name, reason;
  JobState state = JobState::kDone;
  bool has_best = false;
  double best_f = 0;
  std::vector<double> best_x;
  std::vector<std::string> free_names;
  std::vector<double> best_params;
  std::string tuning_preset, metrics_json, metrics_text;
  std::vector<GenerationRecordMsg> history;
  uint64_t evaluations = 0;
  double elapsed_s = 0;
  uint64_t failed_requests = 0, lost_requests = 0;
  std::vector<std::string> failures;  // "<count> x <reason>"
};

struct WorkerInfoMsg {
  std::string worker_id, host;
  int32_t pid = 0;
  uint32_t threads = 0, capacity = 0;
  std::string build;  // tuning::BuildFingerprint() of the worker's scoring code
};

struct CoordinatorInfoMsg {
  std::string coordinator_id, host;
  int32_t pid = 0;
  int64_t started_unix_ms = 0;
  std::string store;
};

struct WorkerStatusMsg {
  std::string worker_id, host;
  uint32_t threads = 0, capacity = 0, in_flight = 0;
  bool alive = false;
  uint64_t evaluated = 0;
  std::string build;
  bool compatible = true;  // scores like the coordinator's build: only then is it sent work
};

}  // namespace transport
