// The coordinator's logic with no DDS, no store and no clock: jobs from acceptance to their
// result, each generation's candidates handed to workers (dispatcher.h), the termination rules
// (optim::Driver), checkpoints, statuses and progress. It consumes events (a job submitted or
// resumed, a cancel, a worker announced, matched or gone, a result, the store failing or
// recovering, a tick with the current time) and answers with actions (requests to send, statuses
// and progress to publish, store writes in order). The coordinator (coordinator.h) is the shell
// that turns DDS samples into these events and the actions into DDS writes and store posts; the
// unit tests drive this class with virtual time and in-process "workers".
//
// Determinism: a generation is proposed whole, its scores are placed by candidate index whoever
// returns them and whenever, and only a complete generation is told to the optimiser. The
// simulation is bit-identical on every worker, so a job's history and result depend on its
// specification and seed only: not on the number of workers, the order of arrival, or a worker
// that died mid-generation.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "job.pb.h"
#include "jobspec/jobspec.h"
#include "optim/optimizer.h"
#include "optim/run.h"
#include "service.pb.h"
#include "service/dispatcher.h"
#include "tuning/tuning_problem.h"

namespace service {

struct CoreOptions {
  DispatchLimits dispatch;
  // Progress samples of a job go out for its first generation, then at most this often, and for
  // its last one; its durable status at most every `status_interval` while it runs.
  std::chrono::milliseconds progress_interval{50};
  std::chrono::milliseconds status_interval{200};
  // The optimiser's state goes to the store after a generation at most this often, with the
  // records of every generation since the last checkpoint. A crash loses at most this much work,
  // which the resumed job, being deterministic, does again with the same result. A checkpoint
  // costs an encoding here and an SQLite transaction on the write-behind thread, about 0.2 ms:
  // more than a whole generation of cheap evaluations (docs/performance.md). 0: every generation.
  std::chrono::milliseconds checkpoint_interval{250};
  jobspec::JobLimits limits;  // what a job may ask for; beyond it the job is rejected
  // What the unfinished jobs may hold in memory together (their populations, optimiser states and
  // texts, as HeldBytes estimates them); a job that would go beyond it is rejected, saying so.
  size_t max_held_bytes = size_t{2} << 30;
  // Scores are checked, not trusted. After every generation its best, the optimiser's new leader
  // and a fraction `audit_fraction` of its candidates (drawn from the job's seed, so the same for
  // every run of a job) are scored again by a worker other than the one that scored them; a job
  // ends only when its audits are in. Two scores that differ are proof that one worker is wrong:
  // the coordinator's own replay decides which, that worker is quarantined, and every job it
  // scored for goes back to the generation before its first score and runs again without it
  // (deterministic, so the result is the one honest workers give). An audit does not change the
  // optimiser's evaluations or its result.
  bool audit = true;
  double audit_fraction = 0.02;
  // The referee: the coordinator's own score of a candidate (default: tuning::TuningProblem).
  std::function<optim::Evaluation(const tuning::TuningJob&, const optim::Vector&)> replay;
};

// The time of an event: the steady clock for deadlines, intervals and a job's elapsed time; the
// wall clock only for the stamps that clients list.
struct Now {
  std::chrono::steady_clock::time_point steady{};
  int64_t unix_ms = 0;
};

// The coordinator's replay of a finished job's best: a job "done" whose best the replay does not
// score to the same bits becomes "failed", saying so (no worker confirmed it: the audits were
// waived, or the workers that scored it agree on a wrong score). Returns that reason, or empty.
std::string ConfirmBest(const tuning::TuningJob& job, tuner::v1::JobRecord& record);

class CoordinatorCore {
 public:
  using State = tuner::v1::Job::State;

  // ---- actions ----
  // Store writes, to be made in the order given.
  struct SaveState {
    std::string job_id;
    State state;
    std::string message;
  };
  struct SaveCheckpoint {  // after a completed generation (CoreOptions::checkpoint_interval)
    std::string job_id;
    int generation = 0;
    std::string state;                 // checkpoint::EncodeState of the optimiser
    std::vector<std::string> records;  // tuner.v1.GenerationRecords since the last one, to `generation`
    double elapsed_s = 0;
  };
  // The job is over: its result. The result and the final status are published once it is stored
  // (never before); until then the job's status says it is storing its result.
  // The record has no detailed metrics yet: flying the best on every scenario and linearising it
  // takes a simulation per scenario, too long for the event thread, so the shell adds them
  // (report::AddJobMetrics) on its store thread, before the record is stored.
  struct SaveResult {
    tuner::v1::JobRecord record;
    double elapsed_s = 0;
    std::shared_ptr<const tuning::TuningJob> job;
  };
  using StoreWrite = std::variant<SaveState, SaveCheckpoint, SaveResult>;

  struct Quarantined {
    std::string worker, why;
  };
  struct Actions {
    std::vector<std::string> hung;               // workers newly set aside: a request timed out
    std::vector<Quarantined> quarantined;        // workers proven wrong by an audit
    std::vector<Dispatcher::Request> requests;   // to send, in order; the candidates: Batch()
    std::vector<std::string> specs;              // jobs whose specification to publish (Spec())
    std::vector<tuner::v1::JobStatus> statuses;  // to publish, as they were when asked for
    std::vector<tuner::v1::Progress> progress;
    std::vector<StoreWrite> store;
  };

  CoordinatorCore(const CoreOptions& options, uint64_t first_request_id);

  // What the events since the last call asked for; clears them.
  Actions TakeActions();

  // ---- jobs ----
  // A new job (already in the store as queued). Empty: accepted; otherwise why it is rejected,
  // naming the field and the value (the shell records and publishes the rejection); `name`
  // receives the job's name when its text got that far.
  std::string Submit(const std::string& job_id, const std::string& client_id, const std::string& spec_text,
                     const Now& now, std::string* name = nullptr);
  // A stored, unfinished job that a restarted coordinator takes up again at its last checkpoint.
  struct Stored {
    std::string job_id, client_id, spec_text;
    std::string checkpoint;                // empty: no generation was completed
    std::vector<std::string> generations;  // GenerationRecords up to the checkpoint
    double elapsed_s = 0;
    int64_t submitted_unix_ms = 0;
  };
  std::string Resume(const Stored& s);  // empty: resumed; otherwise why it cannot be
  // A client's cancel: the job ends before its next generation (or at once when one is open).
  bool Cancel(const std::string& job_id);
  bool Contains(const std::string& job_id) const { return jobs_.count(job_id) > 0; }
  int Active() const;  // queued or running
  std::vector<std::string> Unfinished() const;  // the ids of the jobs not ended, in id order
  int ActiveOf(const std::string& client_id) const;  // queued or running, submitted by `client_id`
  // Who submitted a job this core holds ("client.alice", transport::Tenant::Key); nullptr if it holds none.
  const std::string* OwnerOf(const std::string& job_id) const;
  // What a job holds while it runs, as estimated for the memory budget: its text and about eight
  // vectors of the free parameters per member of its population (batch, positions, personal
  // bests, velocities, the state kept for a rewind, the request payloads).
  static size_t HeldBytes(const tuning::TuningJob& job, size_t spec_bytes);
  // The shell has published the finished job's result: its status no longer shows the store's
  // trouble. Remove() then forgets the job.
  void Published(const std::string& job_id);
  void Remove(const std::string& job_id);

  tuner::v1::JobStatus Status(const std::string& job_id, const Now& now) const;
  const tuner::v1::JobSpec& SpecOf(const std::string& job_id) const;
  const std::string& FingerprintOf(const std::string& job_id) const;  // tuning::JobFingerprint
  // The candidates of a job's open generation, by index.
  const std::vector<optim::Vector>& Batch(const std::string& job_id) const;
  // The free vectors a request carries, in its order (from the open generation, or an audit's own).
  std::vector<const optim::Vector*> Payload(const Dispatcher::Request& request) const;

  // ---- workers ----
  // Workers announced, matched or gone, and requests that could not be sent, go to the
  // dispatcher directly; a job's effect of them shows at the next Tick.
  Dispatcher& dispatch() { return dispatch_; }
  const Dispatcher& dispatch() const { return dispatch_; }
  // A worker's answer (see Dispatcher::Answered); `scores` has one per candidate of the request
  // when it carries scores.
  Dispatcher::Outcome Answered(uint64_t request_id, const std::string& worker, const std::string& participant,
                               bool handed_back, const std::string& failure, double eval_seconds,
                               const std::vector<optim::Evaluation>& scores);

  // ---- the store ----
  // While the store cannot be written, no job is accepted (the shell's part), no generation is
  // started, no job finishes, and statuses say "paused" with the store's error. Called on every
  // turn; the statuses go out when the store's state changes.
  void StoreHealth(bool failing, const std::string& error, const Now& now);

  // ---- time ----
  // Expires late requests, completes generations, applies the termination rules, starts the next
  // generations and chooses the requests that go out now.
  void Tick(const Now& now);

 private:
  struct Job {
    std::string id, client;
    size_t spec_bytes = 0;
    tuner::v1::JobSpec pb;
    std::shared_ptr<const tuning::TuningJob> job;
    std::unique_ptr<optim::Optimizer> opt;
    std::unique_ptr<optim::Driver> driver;  // over `opt`: asks, tells, and decides when the job ends
    State state = tuner::v1::Job::QUEUED;
    std::string message;
    std::string fingerprint;
    std::vector<tuner::v1::GenerationRecord> history;
    std::atomic<bool> cancel{false};
    bool started_running = false;
    std::chrono::steady_clock::time_point started{};
    double elapsed_before_s = 0;
    int64_t submitted_unix_ms = 0, finished_unix_ms = 0;
    bool best_feasible = false;  // of the last completed generation
    bool unpublished = false;    // finished, its result not yet out
    uint32_t progress_sent = 0;  // generation of the last progress sample
    std::chrono::steady_clock::time_point last_progress{}, last_status{}, last_checkpoint{};
    std::vector<std::string> unsaved;  // records of the generations since the last checkpoint
    bool checkpointed = false;         // since the job was admitted (or resumed)
    std::string fail_reason;  // set: the job ends "failed" with it
    // The optimiser's state at the start of the open generation (null: the fresh one), and for
    // each worker the first generation that told the optimiser a score of its, with the state
    // before it (shared between workers that started together): where a quarantine rewinds to.
    std::shared_ptr<const optim::OptimizerState> start_state;
    std::map<std::string, int> first_told;
    std::map<int, std::shared_ptr<const optim::OptimizerState>> snapshots;
    optim::StopReason stop = optim::StopReason::kNone;  // the driver said stop; audits are still out
    std::unique_ptr<tuning::TuningProblem> referee;     // built at the first disagreement
    int rewinds = 0;
    // The lowest f so far among feasible and among infeasible candidates (GenerationRecord).
    std::optional<double> best_feasible_f, best_infeasible_f;
    // The open generation's timeline, for its record: when its first and last requests went out,
    // and the turns in which its first and last scored answers were taken. An answer is timed by
    // the Tick that follows it (the shell ticks in the turn it takes results in).
    struct Timeline {
      std::optional<std::chrono::steady_clock::time_point> first_sent, last_sent, first_answer, last_answer;
      bool answered = false;  // an answer since the last Tick
    } timeline;
  };

  // Parses and resolves the specification and builds the optimiser and its driver; throws.
  std::unique_ptr<Job> Build(const std::string& id, const std::string& client, const tuner::v1::JobSpec& pb) const;
  double Elapsed(const Job& j, std::chrono::steady_clock::time_point now) const;
  Job& Get(const std::string& id);
  const Job& Get(const std::string& id) const;
  void Admit(std::unique_ptr<Job> j, const Now& now);
  void QueueStatus(Job& j, const Now& now);
  void QueueProgress(Job& j, const Now& now);
  void StartGeneration(Job& j);
  void CompleteGeneration(Job& j, const Now& now);
  void Checkpoint(Job& j, double elapsed_s, const Now& now);
  void Finish(Job& j, optim::StopReason reason, const Now& now);
  void Fail(Job& j, const std::string& why, const Now& now);
  void Advance(Job& j, const Now& now);
  // The audits of a told generation (CoreOptions::audit), and what a disagreement proves.
  void ChooseAudits(Job& j, int generation, const std::vector<optim::Vector>& batch,
                    const std::vector<optim::Evaluation>& scores);
  void Arbitrate(const Dispatcher::Outcome::Mismatch& m, const std::string& job_id, const std::string& auditor,
                 const Now& now);
  void Quarantine(const std::string& worker, const std::string& why, const Now& now);
  void Rewind(Job& j, int generation, const std::string& why, const Now& now);
  static void BestsFromHistory(Job& j);

  CoreOptions options_;
  Dispatcher dispatch_;  // unfinished jobs' generations, workers and requests
  std::map<std::string, std::unique_ptr<Job>> jobs_;
  bool store_failing_ = false;
  std::string store_error_;
  // Audits answered with another score, with the job and the auditor, settled at the next Tick.
  struct Disagreement {
    Dispatcher::Outcome::Mismatch mismatch;
    std::string job, auditor;
  };
  std::vector<Disagreement> disagreements_;
  Actions out_;
};

}  // namespace service
