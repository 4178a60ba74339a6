// What the service's processes agree on besides the records of idl/service.proto, which every
// topic of idl/tuning.idl carries as bytes: the wire revision, the workers' partitions, and the
// conversion of a candidate's score. Nothing here depends on DDS.
#pragma once

#include <cstdint>
#include <optional>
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
// The certificate subject whose permissions grant that partition, as deploy/secure/make-credentials.sh
// binds them (under DDS Security, the only holder that can write there).
inline std::string WorkerSubject(const std::string& worker_id) { return "CN=" + worker_id + ",O=nlpid-tuner,OU=worker"; }

// Whoever submits, cancels or asks for results writes in a partition of its own,
// tuner.tenant.<role>.<name>, and a client reads its jobs' statuses, progress and results there;
// under DDS Security its permissions grant it that one partition, so the partition a sample
// arrived in names its sender (docs/service.md, "Job ownership"). Monitors write and read in the
// default partition, where the coordinator publishes every job.
enum class Role { kClient, kAdmin, kMonitor };
inline const char* RoleName(Role r) {
  switch (r) {
    case Role::kClient:
      return "client";
    case Role::kAdmin:
      return "admin";
    case Role::kMonitor:
      return "monitor";
  }
  return "?";
}
// "client", "admin" or "monitor"; nullopt for anything else.
inline std::optional<Role> RoleFromName(const std::string& s) {
  for (Role r : {Role::kClient, Role::kAdmin, Role::kMonitor}) {
    if (s == RoleName(r)) return r;
  }
  return std::nullopt;
}
struct Tenant {
  Role role = Role::kClient;
  std::string name;
  std::string Key() const { return std::string(RoleName(role)) + "." + name; }  // "client.alice", a job's owner
};
constexpr const char* kTenantPrefix = "tuner.tenant.";
// A reader of every tenant's partition.
constexpr const char* kEveryTenant = "tuner.tenant.*";
// The partition of a client or an admin (a monitor writes in the default partition).
inline std::string TenantPartition(const Tenant& t) { return kTenantPrefix + t.Key(); }
// The tenant a writer's partition names; nullopt when it names none (the default partition, a
// worker's, a monitor's, or no name).
inline std::optional<Tenant> TenantOfPartition(const std::string& partition) {
  const std::string prefix = kTenantPrefix;
  if (partition.compare(0, prefix.size(), prefix) != 0) return std::nullopt;
  const std::string rest = partition.substr(prefix.size());
  const size_t dot = rest.find('.');
  if (dot == std::string::npos || dot + 1 == rest.size()) return std::nullopt;
  const std::optional<Role> role = RoleFromName(rest.substr(0, dot));
  if (!role || *role == Role::kMonitor) return std::nullopt;
  return Tenant{*role, rest.substr(dot + 1)};
}
// The partition in which the coordinator publishes a copy of a job's statuses, progress and
// result for its owner (a job's recorded owner, "client.alice"); "" when the owner is no tenant
// (a job of a store written before owners were recorded).
inline std::string OwnerPartition(const std::string& owner) {
  const std::string p = kTenantPrefix + owner;
  return TenantOfPartition(p) ? p : "";
}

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
