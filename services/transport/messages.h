// What the service's processes agree on besides the records of idl/service.proto, which every
// topic of idl/tuning.idl carries as bytes: the wire revision, the workers' partitions, and the
// conversion of a candidate's score. Nothing here depends on DDS.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "optim/problem.h"
#include "service.pb.h"

namespace transport {

// Raised whenever a topic's type or meaning changes (idl/tuning.idl, idl/service.proto), so that a
// coordinator gives no work to a worker whose topics it may not share. 2: the job spec as a
// JobSpecRecord; 3: the evaluation requests and results as EvalRequest and EvalResult records.
constexpr uint32_t kWireRevision = 3;

// The partition in which a worker announces itself, receives its requests and writes its results
// ("*" for a reader of every worker's).
inline std::string WorkerPartition(const std::string& worker_id) { return "tuner.worker." + worker_id; }

// The job state (idl/service.proto; its names for people: common/job_state.h).
using JobState = tuner::v1::Job::State;

// A candidate's score on the wire (tuner.v1.CandidateScore) and in the optimiser
// (optim::Evaluation): the one conversion between the two.
static_assert(static_cast<int>(optim::EvalStatus::kOk) == tuner::v1::CandidateScore::OK &&
              static_cast<int>(optim::EvalStatus::kInfeasible) == tuner::v1::CandidateScore::INFEASIBLE &&
              static_cast<int>(optim::EvalStatus::kFailed) == tuner::v1::CandidateScore::FAILED);
inline void PutScore(const optim::Evaluation& e, tuner::v1::CandidateScore* out) {
  out->set_f(e.f);
  out->set_violation(e.violation);
  out->set_status(static_cast<tuner::v1::CandidateScore::Status>(e.status));
}
// A status the wire does not define is a failure here; the coordinator refuses such a result as
// malformed before it asks (a worker of this build never sends one).
inline optim::Evaluation ScoreOf(const tuner::v1::CandidateScore& s) {
  const bool known = tuner::v1::CandidateScore::Status_IsValid(s.status());
  return optim::Evaluation{s.f(), s.violation(), known ? static_cast<optim::EvalStatus>(s.status()) : optim::EvalStatus::kFailed};
}

}  // namespace transport
