// The service's messages as plain C++ values, one per DDS topic of idl/tuning.idl, and the
// protobuf records (idl/service.proto) that the status, progress and result topics carry as bytes.
// Nothing here depends on DDS: the transport library converts them to and from the idlc-generated
// types.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "common/job_state.h"
#include "service.pb.h"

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

// The job state, the status, progress, result and worker-status records are protobuf messages
// (idl/service.proto): their envelopes carry them as bytes.
using JobState = tuner::v1::Job::State;
using common::IsTerminal;
using common::JobStateName;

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


}  // namespace transport
