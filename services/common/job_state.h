// The job state (tuner.v1.Job.State, idl/service.proto) as people read it, and which states are
// final. Shared by the transport, the coordinator, the store's readers and every report.
#pragma once

#include "service.pb.h"

namespace common {

inline const char* JobStateName(tuner::v1::Job::State s) {
  switch (s) {
    case tuner::v1::Job::QUEUED:
      return "queued";
    case tuner::v1::Job::WAITING_FOR_WORKERS:
      return "waiting for workers";
    case tuner::v1::Job::RUNNING:
      return "running";
    case tuner::v1::Job::DONE:
      return "done";
    case tuner::v1::Job::REJECTED:
      return "rejected";
    case tuner::v1::Job::CANCELLED:
      return "cancelled";
    case tuner::v1::Job::FAILED:
      return "failed";
    case tuner::v1::Job::COORDINATOR_LOST:
      return "coordinator lost";
    case tuner::v1::Job::PAUSED:
      return "paused";
    case tuner::v1::Job::ABANDONED:
      return "abandoned";
    default:
      return "?";
  }
}

inline bool IsTerminal(tuner::v1::Job::State s) {
  return s == tuner::v1::Job::DONE || s == tuner::v1::Job::REJECTED || s == tuner::v1::Job::CANCELLED ||
         s == tuner::v1::Job::FAILED || s == tuner::v1::Job::ABANDONED;
}

// Whether a job that ended this way has a result record: a rejected job never ran, and an
// abandoned one was left to another coordinator (or to no one) without one.
inline bool EndsWithResult(tuner::v1::Job::State s) {
  return IsTerminal(s) && s != tuner::v1::Job::REJECTED && s != tuner::v1::Job::ABANDONED;
}

}  // namespace common
