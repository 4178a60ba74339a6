// The coordinator: accepts jobs from any number of clients, runs each job's optimiser
// generation by generation, and sends every evaluation to a live worker over DDS.
//
// Determinism: a generation is proposed whole, its candidates are scored wherever and whenever
// workers reply, results are placed by candidate index, and only a complete generation is told
// to the optimiser. The simulation is bit-identical on every worker, so a job's history and
// result depend on its specification and seed only: not on the number of workers, the order of
// arrival, or a worker that died mid-generation.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <deque>
#include <map>
#include <functional>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "job.pb.h"
#include "jobspec/jobspec.h"
#include "optim/optimizer.h"
#include "optim/run.h"
#include "service/dispatcher.h"
#include "store/job_store.h"
#include "transport/bus.h"
#include "tuning/tuning_problem.h"

namespace service {

struct CoordinatorOptions {
  uint32_t domain_id = 0;
  std::string store_path = "tuner-jobs.sqlite";
  // A request not answered by then is given to another worker (the lease normally notices a
  // dead worker much sooner).
  std::chrono::milliseconds request_timeout{60000};
  // A candidate that workers report they could not evaluate is retried on another worker; after
  // this many such failures the job ends "failed" (never "done" with a made-up score).
  int max_attempts = 3;
  // A candidate whose requests are lost this often (their workers died, hung or left without
  // answering) also fails the job: it may be what brings workers down. A lost request is not
  // held against the candidate below this limit, so faults do not change a job's result.
  int max_losses = 10;
  std::chrono::milliseconds tick{20};
  // Progress samples of a job go out for its first generation, then at most this often, and for
  // its last one.
  std::chrono::milliseconds progress_interval{50};
  jobspec::JobLimits limits;  // what a job may ask for; beyond it the job is rejected
  // Jobs queued or running at once; a submission beyond it is rejected with the limit named (each
  // job holds its generation and optimiser state in memory).
  int max_active_jobs = 500;
  // One coordinator per domain. At start a coordinator announces itself and listens for `probe`;
  // if an older one (earlier start, then smaller id) is alive, it waits up to `standby` for it to
  // go (a coordinator restarted after a crash waits for its predecessor's lease to end) and
  // otherwise refuses to start. One that meets an older one later stops at once.
  std::chrono::milliseconds probe{500};
  std::chrono::milliseconds standby{10000};
  // A finished job leaves memory once its result is stored and published. Its result stays on
  // the durable result topic for `result_linger` (so that a client that is watching, or comes
  // soon, has it), then goes; afterwards it is read from the store when a client asks
  // (tuner_result_request) and lingers again. At most `max_served_results` results are held at
  // once (the least recently asked for go first).
  std::chrono::milliseconds result_linger{60000};
  int max_served_results = 256;
  // The statuses of the most recent finished jobs that stay published for `tunectl list`; older
  // ones go from the topic (their results stay fetchable by id).
  int max_listed_finished = 1000;
};

class Coordinator {
 public:
  explicit Coordinator(const CoordinatorOptions& options);
  ~Coordinator();
  // Serves until `stop` becomes true (checked at least every tick, and at once after Wake()).
  void Run(const std::atomic<bool>& stop);
  // Wakes Run's wait from another thread (a stop request). Thread-safe.
  void Wake() { wake_.Trigger(); }

 private:
  using Clock = std::chrono::steady_clock;
  // A job: its specification, optimiser and record. Who evaluates its open generation is the
  // dispatcher's (dispatcher.h).
  struct Job {
    std::string id, client, spec_text;
    tuner::v1::JobSpec pb;
    std::unique_ptr<tuning::TuningJob> job;
    std::unique_ptr<optim::Optimizer> opt;
    std::unique_ptr<optim::Driver> driver;  // over `opt`: asks, tells, and decides when the job ends
    transport::JobState state = tuner::v1::Job::QUEUED;
    std::string message;
    bool batch_open = false;
    std::string fingerprint;  // tuning::JobFingerprint of the resolved job
    std::vector<optim::Evaluation> evals;  // of the driver's open batch, by candidate index
    std::vector<tuner::v1::GenerationRecord> history;
    Clock::time_point started;
    double elapsed_before_s = 0;
    std::atomic<bool> cancel{false};
    std::chrono::steady_clock::time_point last_status{};
    bool started_running = false;
    std::string fail_reason;  // set: the job ends "failed" with it
    // A finished job's result waits here until the store has it: nothing is published unstored.
    std::optional<tuner::v1::JobRecord> unpublished;
    std::shared_ptr<std::atomic<bool>> stored;
    int64_t submitted_unix_ms = 0, finished_unix_ms = 0;  // wall clock, for clients' listings
    bool best_feasible = false;                           // of the last completed generation
    uint32_t progress_sent = 0;                           // generation of the last progress sample
    Clock::time_point last_progress{};
  };
  // What the coordinator holds of a worker besides the dispatcher's record: what it announced, and
  // the writer that reaches only it.
  struct WorkerLink {
    transport::WorkerInfoMsg info;
    std::unique_ptr<transport::Writer<transport::EvalRequestMsg>> writer;
  };

  // Throws std::runtime_error when another coordinator serves the domain (see `standby`).
  void ClaimDomain();
  // The older live coordinator among those seen so far, if any.
  const transport::CoordinatorInfoMsg* OlderPeer();
  void Restore();
  void HandleSubmits();
  // Notices the store failing or recovering, and says so in every job's status.
  void WatchStore();
  // Publishes the results (and final statuses) of finished jobs that the store now holds.
  void PublishStored();
  // Runs one DDS write; a failure is logged (once per kind until one succeeds) and reported as
  // false, never thrown: a status or progress sample that cannot go out now is not a reason to stop.
  bool Send(const char* what, const std::function<void()>& write);
  void Resend();  // statuses and specs whose last write failed
  void HandleControls();
  // Writes again the stored results that clients ask for, and lets go of those no one asked for
  // lately, and of the statuses of old finished jobs.
  void HandleResultRequests();
  void ExpireServed();
  void Serve(const std::string& job_id, Clock::time_point now);
  // A finished job whose result and status are out leaves memory (once no write of it is pending).
  void RetireFinished();
  void ListFinished(const std::string& job_id);
  void HandleWorkers();
  void HandleResults();
  void CheckDeadlines();
  void AdvanceJobs();
  void Dispatch();
  void PublishWorkers(bool force);
  // Whether a sample about worker `worker_id` comes from a writer in that worker's partition
  // (logs the first refusal per writer).
  bool FromWorkerPartition(const transport::WriterIdentity& w, const std::string& worker_id, const char* what);

  void Accept(const transport::JobSubmitMsg& m);
  void Reject(const std::string& id, const std::string& name, const std::string& why);
  void StartDriver(Job& j);
  void StartGeneration(Job& j);
  void CompleteGeneration(Job& j);
  void Finish(Job& j, optim::StopReason reason);
  void Fail(Job& j, const std::string& why);
  void PublishStatus(Job& j);
  void PublishProgress(Job& j);  // of the last completed generation
  void PublishSpec(Job& j);
  double Elapsed(const Job& j) const;
  void Checkpoint(Job& j);

  CoordinatorOptions options_;
  transport::Domain domain_;
  transport::Writer<transport::CoordinatorInfoMsg> presence_;
  transport::Reader<transport::CoordinatorInfoMsg> peers_;
  transport::CoordinatorInfoMsg me_;
  std::map<std::string, transport::CoordinatorInfoMsg> peer_map_;  // live ones, by id
  store::JobStore store_;
  store::WriteBehind writes_;
  transport::Reader<transport::JobSubmitMsg> submits_;
  transport::Reader<transport::JobControlMsg> controls_;
  transport::Reader<transport::ResultRequestMsg> result_requests_;
  transport::Reader<transport::EvalResultMsg> results_;
  transport::Reader<transport::WorkerInfoMsg> worker_info_;
  transport::Writer<tuner::v1::JobStatus> status_;
  transport::Writer<transport::JobSpecMsg> specs_;
  transport::Writer<tuner::v1::Progress> progress_;
  transport::Writer<tuner::v1::JobRecord> result_;
  transport::Writer<tuner::v1::WorkerStatus> worker_status_;
  transport::WaitSet waitset_;
  transport::Guard wake_;  // triggered by Wake(): the stop request reaches the wait at once

  std::map<std::string, std::unique_ptr<Job>> jobs_;
  Dispatcher dispatch_;  // unfinished jobs' generations, workers and requests
  std::map<std::string, WorkerLink> links_;
  Clock::time_point last_worker_publish_{};
  std::set<std::string> refused_writers_;
  bool store_failing_ = false;
  std::set<std::string> failing_writes_;  // kinds of write whose last attempt failed
  // Jobs whose last status or spec write failed: sent again on the next turn.
  std::set<std::string> status_to_resend_, spec_to_resend_;
  Clock::time_point last_peer_check_{};
  std::string sync_store_error_;                      // a failed direct write (a submission's insert)
  std::vector<transport::JobSubmitMsg> deferred_;     // submissions to insert once the store works
  Clock::time_point last_deferred_try_{};
  std::vector<std::string> unpublished_;              // ids of finished jobs awaiting their store write
  std::vector<std::string> retiring_;                 // finished, published: leave memory when no write is pending
  std::map<std::string, Clock::time_point> served_;   // results on the result topic, and until when
  std::deque<std::string> listed_finished_;           // finished jobs whose status is published, oldest first
  Clock::time_point last_expiry_{};
  int retired_since_trim_ = 0;
  Clock::time_point last_trim_{};
};

}  // namespace service
