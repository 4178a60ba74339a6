// The client side of the service, as used by tunectl and the integration tests: submit jobs,
// follow their status and progress, fetch results, cancel, list workers.
#pragma once

#include <chrono>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "transport/bus.h"

namespace service {

// Who this process is to the service: TUNER_IDENTITY (the name of its credentials, as for every
// participant; else the login name) in the role TUNER_ROLE names, else the one the credentials'
// folder records (make-credentials.sh writes <folder>/role), else "client". Throws
// std::invalid_argument naming the variable and the value when either is unusable.
transport::Tenant DefaultIdentity();

class Client {
 public:
  // A client submits, cancels and sees its own jobs; an admin sees and cancels every job; a
  // monitor sees every job and changes nothing (docs/service.md, "Job ownership").
  explicit Client(uint32_t domain_id, transport::Tenant identity = DefaultIdentity());
  // A client of the given name.
  Client(uint32_t domain_id, const std::string& name) : Client(domain_id, transport::Tenant{transport::Role::kClient, name}) {}

  // Publishes the job (text format) under a fresh id and returns the id. Throws
  // std::invalid_argument for a monitor, which may not submit.
  std::string Submit(const std::string& spec_text);
  void Cancel(const std::string& job_id);  // likewise
  const transport::Tenant& identity() const { return identity_; }

  // Waits up to `timeout` for a coordinator and its durable state (for a client, the state of
  // its own jobs); false if none answered.
  bool Connect(std::chrono::milliseconds timeout);
  // The latest status of every job known so far (updated by Poll): this client's own, or every
  // job for an admin or a monitor.
  const std::map<std::string, tuner::v1::JobStatus>& statuses() const { return statuses_; }
  std::optional<tuner::v1::JobStatus> Status(const std::string& job_id) const;
  std::optional<tuner::v1::Progress> Progress(const std::string& job_id) const;
  std::optional<tuner::v1::JobRecord> Result(const std::string& job_id) const;
  // Asks the coordinator to publish a finished job's result again (it stays on the topic only for
  // a while after the job ends; later the coordinator reads it from its store). Repeated asks for
  // one job are sent at most every two seconds.
  void RequestResult(const std::string& job_id);
  // The result of a finished job, asked for as needed, waiting up to `timeout`; nullopt when
  // none came: the job is unknown, unfinished or rejected (said at once by its status), or the
  // coordinator did not answer.
  std::optional<tuner::v1::JobRecord> FetchResult(const std::string& job_id, std::chrono::milliseconds timeout);
  std::map<std::string, tuner::v1::WorkerStatus> Workers() const { return workers_; }

  // Takes whatever arrived, waiting at most `timeout` for something to arrive. When the
  // coordinator that published the statuses is lost (its lease expired, or it left), every job
  // that had not ended is shown as tuner::v1::Job::COORDINATOR_LOST until the coordinator is back.
  void Poll(std::chrono::milliseconds timeout);
  // Whether the coordinator this client had found can no longer be reached.
  bool CoordinatorLost() const { return coordinator_lost_; }
  // Polls until `done` returns true or the timeout passes; returns done().
  bool WaitUntil(const std::function<bool()>& done, std::chrono::milliseconds timeout);
  // Waits for a job to reach a terminal state.
  std::optional<tuner::v1::JobStatus> WaitForEnd(const std::string& job_id, std::chrono::milliseconds timeout,
                                                    const std::function<void()>& on_poll = nullptr);

 private:
  transport::Tenant identity_;
  transport::Domain domain_;
  // Created on first use, so that a read-only client (a monitor's credentials permit no writes)
  // never asks for a writer.
  std::unique_ptr<transport::Writer<tuner::v1::JobSubmit>> submit_;
  std::unique_ptr<transport::Writer<tuner::v1::JobControl>> control_;
  std::unique_ptr<transport::Writer<tuner::v1::ResultRequest>> result_request_;
  void MakeResultRequestWriter();
  std::map<std::string, std::chrono::steady_clock::time_point> requested_;  // job -> last ask
  // When this client first saw a job's final status without its result (over all waits, so that
  // short repeated waits still come to ask for it).
  std::map<std::string, std::chrono::steady_clock::time_point> ended_without_result_;
  std::set<std::string> submitted_;  // jobs whose submission is on the topic until the coordinator has them
  transport::Reader<tuner::v1::JobStatus> status_;
  transport::Reader<tuner::v1::Progress> progress_;
  transport::Reader<tuner::v1::JobRecord> result_;
  transport::Reader<tuner::v1::WorkerStatus> worker_status_;
  transport::WaitSet waitset_;
  std::map<std::string, tuner::v1::JobStatus> statuses_;
  std::map<std::string, tuner::v1::Progress> progress_map_;
  std::map<std::string, tuner::v1::JobRecord> results_;
  std::map<std::string, tuner::v1::WorkerStatus> workers_;
  unsigned counter_ = 0;
  bool had_coordinator_ = false, coordinator_lost_ = false;
};

}  // namespace service
