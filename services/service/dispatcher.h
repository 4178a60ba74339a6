// Who evaluates what: the coordinator's bookkeeping of open generations, workers and requests.
// Each job's open generation lives here alone (Work): its slots, who holds them, and the scores
// they were given, which the coordinator's core tells the optimiser once all are in.
// It knows no DDS and reads no clock (the time is an argument), so its rules have unit tests with
// virtual time: request deadlines and reassignment, the attempt and loss limits, hand-back,
// round-robin fairness between jobs, request sizing, and a worker restarted under the same id.
// The coordinator (coordinator.h) turns samples into these calls and the requests it returns into
// DDS writes; the optimiser, the store and the statuses stay there.
//
// Determinism does not depend on anything here: a candidate's score is placed by its index, and a
// generation is told to the optimiser only when every candidate has one, whoever scored it when.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "optim/problem.h"

namespace service {

struct DispatchLimits {
  // A request not answered by then is given to another worker (the lease normally notices a dead
  // worker much sooner), and its worker gets no more work until it answers again.
  std::chrono::milliseconds request_timeout{60000};
  // A candidate that workers report they could not evaluate is retried elsewhere; at this many
  // such failures its job fails (never "done" with a made-up score).
  int max_attempts = 3;
  // A candidate whose requests are lost this often (their workers died, hung or left without
  // answering) fails its job too: it may be what brings workers down. Below the limit a loss is
  // not held against it, so faults do not change a job's result.
  int max_losses = 10;
  // The threads a worker is credited with are learnt, not believed: it starts with this many, and
  // gains one each time it answers a request while every credited thread was busy, up to what it
  // announced and at most `max_worker_threads`; a request it lets time out halves them. A worker
  // that claims 64 threads gets 64 only by answering as 64 threads would.
  uint32_t initial_worker_threads = 1;
  uint32_t max_worker_threads = 256;
  // Once the cost of a candidate is known, a request's deadline is `deadline_factor` times its
  // expected work, at least `min_request_timeout` and at most `request_timeout`.
  double deadline_factor = 10;
  std::chrono::milliseconds min_request_timeout{2000};
  // A request out `speculate_factor` times its expected work while a worker sits idle, with
  // nothing else of its job to send, is sent to that worker too; the first answer counts.
  double speculate_factor = 3;
  // A worker that loses requests (dies, hangs, reconnects or leaves with work) without answering
  // one in between waits `loss_backoff`, doubled with each further loss (at most 30 s); losses
  // after its first count against it, not against the candidates; at `max_worker_losses` in a
  // row it is set aside for the service's life.
  std::chrono::milliseconds loss_backoff{250};
  int max_worker_losses = 5;
};

// Whether two scores are the same bits (the audit's comparison: every worker scores a candidate
// bit for bit alike, so any difference is proof that one of them is wrong).
bool SameScore(const optim::Evaluation& a, const optim::Evaluation& b);
// Why a score cannot be a result (non-finite f, a negative or non-finite violation, a status the
// optimiser does not know); empty when it can.
std::string ScoreProblem(const optim::Evaluation& e);

class Dispatcher {
 public:
  using Time = std::chrono::steady_clock::time_point;

  struct Worker {
    std::string participant;  // the DDS participant that announced it: only it may answer for it
    uint32_t threads = 1, capacity = 1;  // credited (DispatchLimits::initial_worker_threads)
    uint32_t announced_threads = 1, announced_capacity = 1;
    std::string quarantined;  // why it gets no work for the service's life (its scores were wrong)
    bool matched = false;     // requests can reach it
    bool leaving = false;     // announced capacity 0: a clean shutdown is under way
    bool compatible = false;  // scores with the coordinator's build
    bool hung = false;        // let a request time out; gets nothing until it answers again
    int in_flight = 0;
    uint64_t evaluated = 0;
  };
  struct Request {
    uint64_t id = 0;
    std::string job, worker;
    uint32_t generation = 0;
    std::vector<uint32_t> index;  // the candidates of the generation it carries
    uint32_t attempt = 0;         // the most tries any of them has had before
    Time sent{}, deadline{};
    bool speculative = false;     // a copy of a request still out with another worker
    // An audit: candidates of generations already told (`generation` is the first one's), scored
    // again by a worker other than the ones that scored them; their free vectors travel with it.
    bool audit = false;
    std::vector<optim::Vector> x;
  };
  // One job's side of dispatch: its open generation and what its requests met.
  struct Work {
    enum class Slot { kPending, kAssigned, kDone };
    struct Candidate {
      Slot state = Slot::kPending;
      int attempts = 0;  // failures reported by workers
      int losses = 0;    // requests lost with their worker
      uint64_t request = 0;
      uint64_t backup = 0;      // kAssigned: a speculative copy of its request, when one is out
      optim::Evaluation score;  // kDone: the score its answer gave it
      std::string scorer;       // kDone: the worker that gave it
    };
    // A told candidate to be scored again elsewhere (the core chooses which: core.h).
    struct Audit {
      uint32_t generation = 0, index = 0;
      optim::Vector x;
      optim::Evaluation score;  // the first answer's
      std::string scorer;       // whose answer it was: the audit goes to any other worker
      bool assigned = false;
      uint64_t request = 0;
      uint32_t slot = 0;  // its position in that request
    };
    int batch_size = 0;  // the job's fixed request size; 0: chosen here
    std::string client;
    uint64_t ticket = 0;  // when it last had a turn (Next): the least recent goes first
    bool open = false;
    uint32_t generation = 0;
    std::vector<Candidate> candidates;
    size_t done = 0;
    std::vector<Audit> audits;              // outstanding, oldest first
    uint64_t audited = 0, waived = 0;       // audits that agreed; audits no other worker could take
    uint64_t speculated = 0;                // candidates sent again in copies of stragglers
    double cost_per_candidate_s = 0;  // moving average of the workers' reported evaluation time
    // Workers that reported they cannot evaluate this job, and why (they get none of its work).
    std::map<std::string, std::string> unable;
    uint64_t failed_requests = 0, lost_requests = 0;
    std::map<std::string, uint64_t> failure_reasons;  // reason -> how often
    std::string fail_reason;                           // set: the job cannot go on
  };

  // Request ids start at `first_request_id` (the coordinator makes them unique across restarts,
  // so that a reply to an earlier coordinator's request is recognised as unknown).
  Dispatcher(const DispatchLimits& limits, uint64_t first_request_id);

  // ---- jobs, in arrival order (the round-robin order) ----
  // `client`: who submitted it. Workers are shared between clients first (the client that has had
  // the fewest candidates sent goes next), then between a client's jobs in turn.
  void AddJob(const std::string& job, int batch_size, const std::string& client = "");
  // Leaves the rotation; what is still out for it is dropped (late replies find no request).
  void RemoveJob(const std::string& job);
  void OpenGeneration(const std::string& job, uint32_t generation, size_t candidates);
  void CloseGeneration(const std::string& job);
  // The open generation has a score for every candidate.
  bool Complete(const std::string& job) const;
  // The complete generation's scores, by candidate index.
  std::vector<optim::Evaluation> Scores(const std::string& job) const;
  const Work& WorkOf(const std::string& job) const;  // the job must have been added
  // An audit of a told candidate; it goes out once the job's open generation is all assigned.
  void AddAudit(const std::string& job, Work::Audit audit);
  // The job goes back to before generation `generation`: its open generation closes, what is out
  // for it is dropped (uncounted), and audits of that generation or later go.
  void Rewind(const std::string& job, uint32_t generation);
  const std::vector<std::string>& jobs() const { return order_; }

  // ---- workers ----
  struct Announcement {
    enum class Kind { kNew, kKnown, kRestarted } kind = Kind::kNew;
    bool now_leaving = false;  // this announcement began a clean shutdown
    size_t lost = 0;           // requests of the worker's previous incarnation, now lost
  };
  // A presence sample. The same id from another participant is a restarted worker: what its
  // previous incarnation had is lost at once (counted), without waiting for the deadline. The
  // threads and capacity are what the worker claims; it is credited with them as it earns them.
  Announcement Announced(const std::string& id, const std::string& participant, uint32_t threads,
                         uint32_t capacity, bool compatible);
  void Matched(const std::string& id);
  // The worker's presence ended: cleanly (it said it was leaving, or disposed its presence) or by
  // a lost lease. Returns false, and does nothing, for an unknown worker or the end of an earlier
  // incarnation. Its requests are lost (counted unless clean) and jobs forget that it was unable
  // (a worker that comes back may be another build).
  bool Left(const std::string& id, const std::string& participant, bool clean, size_t* lost = nullptr);
  const std::map<std::string, Worker>& workers() const { return workers_; }
  // A worker whose scores were proven wrong gets no work for the service's life, under its id
  // (under DDS Security, its certificate's): what it has out is dropped uncounted, and the open
  // generations' scores it gave are pending again. Returns false if it already was.
  bool Quarantine(const std::string& id, const std::string& why);
  const std::map<std::string, std::string>& quarantined() const { return quarantined_; }
  // Workers set aside since the last call for losing request after request (they are
  // quarantined as above, with that reason; nothing they scored was wrong).
  std::vector<std::pair<std::string, std::string>> TakeSetAside();

  // ---- results ----
  const Request* FindRequest(uint64_t id) const;
  struct Outcome {
    enum class Kind {
      kIgnored,          // late, duplicate, from before a restart, or not from the addressee
      kWrongParticipant, // the addressee's id, but not the participant that announced it
      kHandedBack,       // the worker gave it back unevaluated (it is shutting down): no count
      kFailed,           // the worker could not evaluate it: an attempt, and the job's work avoids it
      kScored,
    } kind = Kind::kIgnored;
    bool answered_again = false;  // a hung worker spoke: it gets work again
    Request request;              // a copy of what was answered (kHandedBack, kFailed, kScored)
    // kScored: the positions k in request.index whose candidates take this answer's scores (the
    // others were scored already or belong to a generation that is over).
    std::vector<size_t> accepted;
    // kScored audits whose two scores differ: one of the two workers is wrong.
    struct Mismatch {
      Work::Audit audit;          // the first score and its scorer
      optim::Evaluation second;   // this answer's
    };
    std::vector<Mismatch> mismatches;
  };
  // An answer to request `id` from worker `worker` (as the sample claims) written by
  // `participant`. `failure` empty: it carries `scores`, one per candidate of the request (in its
  // order), evaluated in `eval_seconds` over all; otherwise it says why the worker could not.
  Outcome Answered(uint64_t id, const std::string& worker, const std::string& participant,
                   bool handed_back, const std::string& failure, double eval_seconds,
                   const std::vector<optim::Evaluation>& scores);

  // ---- time ----
  // Requests past their deadline are lost (counted) and their workers marked hung; returns the
  // workers newly marked.
  std::vector<std::string> Expire(Time now);

  // ---- dispatch ----
  // Round-robin over the jobs with pending candidates, one request at a time, into whichever
  // eligible worker has the most free capacity: every running job gets a share of every worker.
  // The candidates of the returned requests are assigned; the caller sends them in order.
  std::vector<Request> Next(Time now);
  // A request that could not be sent: its candidates go back to pending and it is forgotten.
  void Unsent(const Request& request);

  // Which workers could take a job's work: reachable (requests reach it and it is not leaving),
  // of another build, eligible (of this build and not unable to do the job).
  struct Reach {
    int reachable = 0, other_build = 0, eligible = 0;
  };
  Reach ReachOf(const std::string& job) const;
  bool Eligible(const Worker& w, const std::string& worker_id, const Work& work) const;

 private:
  // Puts a request's candidates back to pending. `count`: the loss (or, with `failure`, the
  // attempt) counts against the candidates' limits; a hand-back counts as nothing.
  void Lose(const Request& request, bool count, bool failure = false, const std::string& why = "");
  // One audit request of job `jid` to the freest eligible worker that did not score what it
  // carries; false if none can go now.
  bool NextAudit(const std::string& jid, Work& j, Time now, std::vector<Request>& out);
  // Copies of the requests out whose `field` (job or worker) is `value`.
  std::vector<Request> RequestsWith(std::string Request::*field, const std::string& value) const;

  DispatchLimits limits_;
  std::map<std::string, Work> jobs_;
  std::vector<std::string> order_;  // arrival order
  uint64_t tickets_ = 0;  // the turn counter: each job keeps the ticket of its last turn
  // The credited threads and capacity of `w` from its credit.
  void Credit(Worker& w, uint32_t credit) const;
  // A speculative copy of job `jid`'s oldest straggling request for an idle worker; false if none.
  bool NextSpeculative(const std::string& jid, Work& j, Time now, std::vector<Request>& out);
  // The deadline of a request of `size` candidates of job `j` sent at `now`.
  Time DeadlineOf(const Work& j, size_t size, Time now) const;
  // A loss of `worker`'s: its streak grows, it waits, and at the limit it is set aside. Returns
  // whether the loss may count against the request's candidates (the first of a streak only).
  bool WorkerLost(const std::string& worker);
  std::map<std::string, Worker> workers_;
  std::map<std::string, std::string> quarantined_;  // by worker id: why
  std::set<std::string> proven_;                    // of those, the ones an audit proved wrong
  struct Streak {
    int losses = 0;  // requests lost in a row, without a scored answer in between
    Time until{};    // gets no work before then
    Time last{};     // when the last loss was counted
  };
  std::map<std::string, Streak> streaks_;  // by worker id, across its incarnations
  std::vector<std::pair<std::string, std::string>> set_aside_;
  // Candidates sent so far, by client (fair queuing: the client that has had the least goes next;
  // one that becomes active starts level with the least served of those active, not with a
  // backlog of turns).
  std::map<std::string, uint64_t> served_;
  void Track(const Request& r, int sign);  // a request begins (+1) or ends (-1)
  Time now_{};  // the latest time the dispatcher was given (Next, Expire)
  std::map<uint64_t, Request> requests_;
  uint64_t next_request_;
};

}  // namespace service
