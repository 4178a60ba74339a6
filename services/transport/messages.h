// The service's messages that are not protobuf records: the request and result of the evaluation
// path, plain C++ values that the transport library converts to and from the idlc-generated types
// (their sequences of doubles cross the wire as CDR, unencoded).
// Every other topic of idl/tuning.idl carries a protobuf record of idl/service.proto as bytes.
// Nothing here depends on DDS.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "service.pb.h"

namespace transport {

// Raised whenever a topic's type or meaning changes (idl/tuning.idl, idl/service.proto), so that a
// coordinator gives no work to a worker whose topics it may not share. 2: the job spec as a
// JobSpecRecord.
constexpr uint32_t kWireRevision = 2;

// The partition in which a worker announces itself, receives its requests and writes its results
// ("*" for a reader of every worker's).
inline std::string WorkerPartition(const std::string& worker_id) { return "tuner.worker." + worker_id; }

// The job state (idl/service.proto; its names for people: common/job_state.h).
using JobState = tuner::v1::Job::State;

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

}  // namespace transport
