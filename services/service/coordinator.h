// The coordinator: accepts jobs from any number of clients, runs each job's optimiser
// generation by generation, and sends every evaluation to a live worker over DDS. This is the
// shell around CoordinatorCore (core.h), which holds the logic: here DDS samples become the
// core's events and its actions become DDS writes and store posts.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <deque>
#include <map>
#include <functional>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "service/core.h"
#include "service/shell_rules.h"
#include "store/job_store.h"
#include "transport/bus.h"

namespace service {

struct CoordinatorOptions {
  uint32_t domain_id = 0;
  std::string store_path = "tuner-jobs.sqlite";
  std::chrono::milliseconds tick{20};
  // The jobs' rules (core.h): request deadline, attempt and loss limits, progress and status
  // intervals, and what a job may ask for.
  CoreOptions core;
  // Jobs queued or running at once; a submission beyond it is rejected with the limit named (each
  // job holds its generation and optimiser state in memory).
  int max_active_jobs = 500;
  // Of those, at most this many per client (by the client id its submissions carry; see
  // docs/service.md for what authenticates it), so that one client cannot fill the service.
  int max_jobs_per_client = 250;
  // A submission larger than this is rejected before anything of it is stored, whoever wrote it.
  size_t max_submission_bytes = size_t{4} << 20;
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
  // Tests only: the first this many writes of each kind (status, job spec, progress, result,
  // worker status) fail as a broken writer's would, to show that each is tried again.
  int fail_writes = 0;
};

// A topic the coordinator writes twice: in the default partition, which monitors and admins read
// (every job), and in the owner's partition, which only that client may read (its own jobs). The
// owner is the record's `owner` field; the key of every instance is its job id.
template <class M>
class OwnedTopic {
 public:
  explicit OwnedTopic(transport::Domain& domain) : domain_(domain), all_(domain) {}
  void Write(const M& m) {
    all_.Write(m);
    if (auto* w = Writer(m.owner())) {
      w->Write(m);
      owner_of_[m.job_id()] = m.owner();
    }
  }
  // Ends or lets go of a job's instance (by `key`'s job id) in both partitions.
  void Dispose(const M& key) { Both(key, [](transport::Writer<M>& w, const M& k) { w.Dispose(k); }); }
  void Unregister(const M& key) { Both(key, [](transport::Writer<M>& w, const M& k) { w.Unregister(k); }); }
  // Creates the owner's writer before the owner has anything to read, so that its readers match
  // (a client that connects is told of its jobs, or of having none, without waiting).
  void Open(const std::string& owner) { Writer(owner); }
  // One deadline for all the writers (a reader that has died stays matched until its lease ends).
  void WaitForAcks(std::chrono::milliseconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    auto left = [&] {
      return std::max(std::chrono::milliseconds(0), std::chrono::duration_cast<std::chrono::milliseconds>(
                                                         end - std::chrono::steady_clock::now()));
    };
    all_.WaitForAcks(left());
    for (auto& [owner, w] : owners_) w->WaitForAcks(left());
  }
  // The owner of a job whose instance the owner's writer holds; nullptr if none does.
  const std::string* OwnerOf(const std::string& job_id) const {
    const auto it = owner_of_.find(job_id);
    return it == owner_of_.end() ? nullptr : &it->second;
  }

 private:
  transport::Writer<M>* Writer(const std::string& owner) {
    const std::string partition = transport::OwnerPartition(owner);
    if (partition.empty()) return nullptr;
    auto& w = owners_[owner];
    if (!w) w = std::make_unique<transport::Writer<M>>(domain_, partition);
    return w.get();
  }
  // The owner's copy first, and forgotten only once both writes have gone (a write that throws
  // leaves the job known to the owner's writer for the next attempt).
  template <class F>
  void Both(const M& key, F&& f) {
    const auto it = owner_of_.find(key.job_id());
    if (it != owner_of_.end()) f(*owners_.at(it->second), key);
    f(all_, key);
    if (it != owner_of_.end()) owner_of_.erase(it);
  }

  transport::Domain& domain_;
  transport::Writer<M> all_;
  std::map<std::string, std::unique_ptr<transport::Writer<M>>> owners_;  // by owner
  std::map<std::string, std::string> owner_of_;  // job -> owner, while its instance is held in the owner's writer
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
  // What the coordinator holds of a worker besides the core's record: what it announced, and the
  // writer that reaches only it.
  struct WorkerLink {
    tuner::v1::WorkerInfo info;
    std::unique_ptr<transport::Writer<tuner::v1::EvalRequest>> writer;
  };
  // A finished job's result waits here until the store has it: nothing is published unstored.
  struct Unpublished {
    std::string job_id;
    std::shared_ptr<tuner::v1::JobRecord> record;  // completed on the store thread; read once `stored`
    std::shared_ptr<std::atomic<bool>> stored;
  };

  // Throws std::runtime_error when another coordinator serves the domain (see `standby`).
  void ClaimDomain();
  // The older live coordinator among those seen so far, if any.
  const tuner::v1::CoordinatorInfo* OlderPeer();
  // Gives way to the older coordinator `older` (met after a partition healed): every job this one
  // has not ended is settled in its store so that no restart on it takes the job up again. A job
  // the older one has ended takes its state; one it runs is handed over to it; one it does not
  // hold is abandoned, and its client is told.
  void StepDown(const tuner::v1::CoordinatorInfo& older);
  void Restore();
  void HandleSubmits();
  void Accept(const tuner::v1::JobSubmit& m);
  // A job that ends without running: rejected, or stored but impossible to resume.
  void EndUnrun(const std::string& id, const std::string& name, transport::JobState state, const std::string& why,
               const std::string& owner, int64_t submitted_unix_ms = 0);
  // The client or admin a sample of a tenant topic comes from, by its writer's partition (logs the
  // first refusal per writer); opens that tenant's writers the first time.
  std::optional<transport::Tenant> Sender(const transport::WriterIdentity& w, const char* what);
  // Notices the store failing or recovering, and tells the core.
  void WatchStore();
  // Carries out what the core asked for: DDS writes and store posts.
  void Perform(CoordinatorCore::Actions&& a);
  // Publishes the results (and final statuses) of finished jobs that the store now holds.
  void PublishStored();
  // Runs one DDS write; a failure is logged (once per kind until one succeeds) and reported as
  // false, never thrown: a status or progress sample that cannot go out now is not a reason to stop.
  bool Send(const char* what, const std::function<void()>& write);
  void Resend();  // statuses, specs and progress whose last write failed
  void HandleControls();
  // Writes again the stored results that clients ask for, and lets go of those no one asked for
  // lately, and of the statuses of old finished jobs.
  void HandleResultRequests();
  void ExpireServed();
  // Writes a finished job's stored result again, if `asker` may read it (nullopt: a monitor).
  void Serve(const std::string& job_id, const std::optional<transport::Tenant>& asker);
  // A finished job whose result and status are out leaves memory (once no write of it is pending).
  void RetireFinished();
  void ListFinished(const tuner::v1::JobStatus& m);  // publishes a finished job's final status
  void HandleWorkers();
  void HandleResults();
  bool SendRequest(const Dispatcher::Request& req);  // false: it could not be written
  void PublishWorkers(bool force);
  // Whether a sample about worker `worker_id` comes from a writer in that worker's partition
  // (logs the first refusal per writer).
  bool FromWorkerPartition(const transport::WriterIdentity& w, const std::string& worker_id, const char* what);
  // Writes `m` (and with `dispose` ends its instance). A failed write is kept in `to_resend` under
  // `key` (its job or worker) to be tried again, unless a later one of the same key goes out first.
  template <class W, class M>
  void Publish(const char* what, W& writer, std::map<std::string, M>& to_resend,
               const std::string& key, const M& m, bool dispose = false) {
    const bool sent = Send(what, [&] {
      writer.Write(m);
      if (dispose) writer.Dispose(m);
    });
    if (sent) {
      to_resend.erase(key);
    } else {
      to_resend[key] = m;
    }
  }
  void PublishSpec(const std::string& job_id);
  void PublishStatus(const tuner::v1::JobStatus& m) { Publish("status", status_, status_to_resend_, m.job_id(), m); }
  void PublishGone(const tuner::v1::WorkerStatus& m) {  // a worker has left
    Publish("worker status", worker_status_, gone_to_resend_, m.worker_id(), m, true);
  }

  CoordinatorOptions options_;
  transport::Domain domain_;
  transport::Writer<tuner::v1::CoordinatorInfo> presence_;
  transport::Reader<tuner::v1::CoordinatorInfo> peers_;
  tuner::v1::CoordinatorInfo me_;
  std::map<std::string, tuner::v1::CoordinatorInfo> peer_map_;  // live ones, by id
  std::map<std::string, std::string> peer_participant_;           // their participants, by id
  store::JobStore store_;
  store::WriteBehind writes_;
  // Submissions, cancels and result requests come from the tenants' partitions (the writer's
  // partition is the sender); monitors ask for results in the default partition.
  transport::Reader<tuner::v1::JobSubmit> submits_;
  transport::Reader<tuner::v1::JobControl> controls_;
  transport::Reader<tuner::v1::ResultRequest> result_requests_;
  transport::Reader<tuner::v1::ResultRequest> monitor_requests_;
  transport::Reader<tuner::v1::EvalResult> results_;
  transport::Reader<tuner::v1::WorkerInfo> worker_info_;
  OwnedTopic<tuner::v1::JobStatus> status_;
  transport::Writer<tuner::v1::JobSpecRecord> specs_;
  OwnedTopic<tuner::v1::Progress> progress_;
  OwnedTopic<tuner::v1::JobRecord> result_;
  transport::Writer<tuner::v1::WorkerStatus> worker_status_;
  transport::WaitSet waitset_;
  transport::Guard wake_;  // triggered by Wake(): the stop request reaches the wait at once

  CoordinatorCore core_;  // the jobs, their generations, the workers and the requests
  std::map<std::string, WorkerLink> links_;
  Every worker_publish_{std::chrono::milliseconds(500)};
  std::set<std::string> refused_writers_;
  std::set<std::string> opened_;  // tenants whose partitions have the coordinator's writers
  bool store_failing_ = false;
  std::set<std::string> failing_writes_;  // kinds of write whose last attempt failed
  // Writes that failed, by job (or worker): sent again on the next turn.
  std::map<std::string, tuner::v1::JobSpecRecord> spec_to_resend_;
  std::map<std::string, tuner::v1::JobStatus> status_to_resend_;
  std::map<std::string, tuner::v1::Progress> progress_to_resend_;
  std::map<std::string, tuner::v1::WorkerStatus> gone_to_resend_;
  std::map<std::string, int> injected_failures_;  // by kind of write (CoordinatorOptions::fail_writes)
  Every peer_check_{std::chrono::milliseconds(100)};
  std::string sync_store_error_;                      // a failed direct write (a submission's insert)
  std::vector<tuner::v1::JobSubmit> deferred_;     // submissions to insert once the store works
  Every deferred_retry_{std::chrono::milliseconds(500)};  // twice a second
  std::vector<Unpublished> unpublished_;              // finished jobs awaiting their store write
  std::vector<std::string> retiring_;                 // finished, published: leave memory when no write is pending
  ServedResults served_{options_.result_linger, options_.max_served_results};  // results on the result topic
  std::deque<std::string> listed_finished_;           // finished jobs whose status is published, oldest first
  Every expiry_{std::chrono::milliseconds(100)};
  int retired_since_trim_ = 0;
  Every trim_{std::chrono::seconds(1)};
  // The time of this turn of the loop, read once at its start (Run).
  Now now_{};
};

}  // namespace service
