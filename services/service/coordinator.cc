#include "service/coordinator.h"

#include <spdlog/spdlog.h>

#include <malloc.h>
#include <unistd.h>

#include <algorithm>
#include <optional>
#include <random>
#include <thread>
#include <tuple>

#include "common/job_state.h"
#include "common/strings.h"
#include "report/job_metrics.h"
#include "tuning/fingerprint.h"

namespace service {
namespace {
int64_t NowUnixMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// Request ids are unique across restarts, so a reply to a request of an earlier coordinator is
// recognised as unknown and ignored.
uint64_t FirstRequestId() {
  return static_cast<uint64_t>(
             std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch())
                 .count())
         << 4;
}

}  // namespace

using transport::JobState;
using transport::WorkerPartition;

Coordinator::Coordinator(const CoordinatorOptions& options)
    : options_(options),
      domain_(options.domain_id),
      presence_(domain_),
      peers_(domain_),
      // The domain is claimed before the store is opened: a coordinator that must not serve never
      // touches a store (which may be the running coordinator's own file).
      store_((ClaimDomain(), options.store_path)),
      writes_(store_, [](const std::string& e) { spdlog::error("job store write failed: {}", e); }),
      submits_(domain_, transport::kEveryTenant),
      controls_(domain_, transport::kEveryTenant),
      result_requests_(domain_, transport::kEveryTenant),
      monitor_requests_(domain_),
      // Workers write their presence and results in their own partitions; one wildcard reader
      // each, and every sample is checked against the partition of the worker it speaks for.
      results_(domain_, WorkerPartition("*")),
      worker_info_(domain_, WorkerPartition("*")),
      status_(domain_),
      specs_(domain_),
      progress_(domain_),
      result_(domain_),
      worker_status_(domain_),
      waitset_(domain_),
      wake_(domain_),
      core_(options.core, FirstRequestId()) {
  waitset_.Attach(wake_.handle());
  waitset_.Attach(submits_.condition());
  waitset_.Attach(controls_.condition());
  waitset_.Attach(result_requests_.condition());
  waitset_.Attach(monitor_requests_.condition());
  waitset_.Attach(results_.condition());
  waitset_.Attach(worker_info_.condition());
  now_ = Now{Clock::now(), NowUnixMs()};
  Restore();
}

Coordinator::~Coordinator() { writes_.Flush(); }

void Coordinator::Run(const std::atomic<bool>& stop) {
  spdlog::info("coordinator serving on domain {} (store {})", options_.domain_id, options_.store_path);
  while (!stop.load()) {
    waitset_.Wait(options_.tick);
    // The one reading of the clock per turn: every rule of time below is given this (shell_rules.h).
    now_ = Now{Clock::now(), NowUnixMs()};
    // Peers are looked at a few times a second, not on every wake-up of the event loop.
    const tuner::v1::CoordinatorInfo* o = peer_check_.Due(now_.steady) ? OlderPeer() : nullptr;
    if (o != nullptr) {
      // Two coordinators met after all (a partition healed, or both started unseen): the younger
      // gives way before it publishes another status or result.
      StepDown(*o);
      throw std::runtime_error("coordinator " + o->coordinator_id() + " (" + o->host() + ", pid " + std::to_string(o->pid()) +
                               ") started earlier and serves this domain too: stopping");
    }
    WatchStore();
    HandleWorkers();
    HandleSubmits();
    HandleControls();
    HandleResults();
    core_.Tick(now_);
    Perform(core_.TakeActions());
    PublishStored();
    Resend();
    RetireFinished();
    HandleResultRequests();
    ExpireServed();
    PublishWorkers(false);
  }
  spdlog::info("coordinator stopping");
}

// ---- one coordinator per domain --------------------------------------------------------------

const tuner::v1::CoordinatorInfo* Coordinator::OlderPeer() {
  for (const auto& r : peers_.Take()) {
    if (r.data.coordinator_id() == me_.coordinator_id()) continue;
    if (r.valid && r.state == transport::InstanceState::kAlive) {
      peer_map_[r.data.coordinator_id()] = r.data;
      peer_participant_[r.data.coordinator_id()] = r.writer.participant;
    } else if (r.state != transport::InstanceState::kAlive) {
      peer_map_.erase(r.data.coordinator_id());
      peer_participant_.erase(r.data.coordinator_id());
    }
  }
  for (const auto& [id, p] : peer_map_) {
    if (std::make_tuple(p.started_unix_ms(), p.coordinator_id()) <
        std::make_tuple(me_.started_unix_ms(), me_.coordinator_id())) {
      return &p;
    }
  }
  return nullptr;
}

void Coordinator::ClaimDomain() {
  std::random_device rd;
  me_.set_host(common::HostName());
  me_.set_pid(static_cast<int32_t>(getpid()));
  me_.set_coordinator_id(me_.host() + "-" + std::to_string(me_.pid()) + "-" + std::to_string(rd() % 1000000));
  me_.set_started_unix_ms(NowUnixMs());
  me_.set_store(options_.store_path);
  presence_.Write(me_);
  const auto start = Clock::now();
  bool told = false;
  for (;;) {
    const tuner::v1::CoordinatorInfo* older = OlderPeer();
    const auto waited = Clock::now() - start;
    if (!older && waited >= options_.probe) return;
    if (older) {
      if (waited >= options_.standby) {
        throw std::runtime_error("another coordinator serves DDS domain " + std::to_string(options_.domain_id) + ": " +
                                 older->coordinator_id() + " on " + older->host() + ", pid " + std::to_string(older->pid()) +
                                 ", store " + older->store() + "; stop it or use another domain");
      }
      if (!told) {
        spdlog::warn("coordinator {} on {} (pid {}) serves this domain; waiting up to {} ms for it to go",
                     older->coordinator_id(), older->host(), older->pid(), options_.standby.count());
        told = true;
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

void Coordinator::StepDown(const tuner::v1::CoordinatorInfo& older) {
  const std::string who =
      "coordinator " + older.coordinator_id() + " (" + older.host() + ", pid " + std::to_string(older.pid()) + ")";
  const std::vector<std::string> mine = core_.Unfinished();
  spdlog::warn("{} started earlier and serves this domain too: settling this coordinator's {} unfinished jobs",
               who, mine.size());
  // What the older one publishes of its jobs: the durable statuses of its writer (its
  // participant). Its history arrives once the new reader has matched that writer (under DDS
  // Security after a key exchange), then samples come until nothing new has come for a while.
  std::map<std::string, tuner::v1::JobStatus> theirs;
  bool heard = false;
  if (!mine.empty()) {
    const std::string participant = peer_participant_[older.coordinator_id()];
    transport::Reader<tuner::v1::JobStatus> statuses(domain_);
    const auto match_end = Clock::now() + std::chrono::seconds(10);
    while (!(heard = statuses.HasWriterOf(participant)) && Clock::now() < match_end) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    if (!heard) spdlog::error("the statuses of {} could not be read: its jobs are not known here", who);
    const auto end = Clock::now() + std::chrono::seconds(10);
    auto quiet_since = Clock::now();
    while (heard && Clock::now() < end && Clock::now() - quiet_since < std::chrono::milliseconds(500)) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      for (const auto& r : statuses.Take()) {
        if (!r.valid || r.writer.participant != participant) continue;
        theirs[r.data.job_id()] = r.data;
        quiet_since = Clock::now();
      }
    }
  }
  for (const std::string& id : mine) {
    const auto it = theirs.find(id);
    JobState state = tuner::v1::Job::ABANDONED;
    std::string why;
    if (it != theirs.end() && common::IsTerminal(it->second.state())) {
      // It ended there (a cancel that reached only the older one, say): it ends here too, and
      // abandoned, since its result (if any) is in the other store.
      const JobState there = it->second.state();
      const std::string& said = it->second.message();
      why = std::string(common::JobStateName(there)) + " on " + who +
            (said.empty() || said == common::JobStateName(there) ? "" : ": " + said) + "; its result is there";
    } else if (it != theirs.end()) {
      why = "handed over to " + who + ", which runs it";
    } else if (!heard) {
      why = "left to " + who + ", whose jobs could not be read here";
    } else {
      why = "abandoned: " + who + " serves this domain and does not hold this job (the two coordinators were "
            "partitioned); submit it again";
    }
    spdlog::warn("job {}: {}", id, why);
    writes_.Post([id, state, why](store::JobStore& s) { s.Finish(id, state, why, "", 0); });
    // The older coordinator speaks for the jobs it holds; the client of one it does not hold
    // hears it from this one, which will say nothing more.
    if (heard && it == theirs.end()) {
      tuner::v1::JobStatus m = core_.Status(id, now_);
      m.set_state(state);
      m.set_message(why);
      m.set_finished_unix_ms(NowUnixMs());
      PublishStatus(m);
    }
  }
  // Bounded: a store that cannot be written must not keep this coordinator from giving way.
  if (!writes_.FlushFor(std::chrono::seconds(10))) {
    spdlog::error("job store {} could not take the settled jobs in 10 s: a restart on it may resume them",
                  options_.store_path);
  }
  status_.WaitForAcks(std::chrono::seconds(2));
}

// ---- jobs arriving ---------------------------------------------------------------------------

void Coordinator::Restore() {
  // One pass over the store: a finished job only republishes its status (its result is read
  // again when a client asks for it); an unfinished one is resumed. Finished jobs are not held.
  std::vector<store::StoredJob> unfinished;
  store_.ForEach([&](store::StoredJob& s) {
    const JobState st = s.state;
    if (!common::IsTerminal(st)) {
      unfinished.push_back(std::move(s));
      return;
    }
    tuner::v1::JobStatus m;
    m.set_job_id(s.job_id);
    m.set_owner(s.client_id);
    m.set_state(st);
    m.set_message(s.message);
    m.set_submitted_unix_ms(s.created_unix_ms);
    m.set_finished_unix_ms(s.updated_unix_ms);
    tuner::v1::JobRecord rec;
    if (!s.result.empty() && rec.ParseFromString(s.result)) {
      m.set_name(rec.name());
      m.set_evaluations(rec.evaluations());
      m.set_best_f(rec.best_f());
      m.set_elapsed_s(rec.elapsed_s());
      m.set_generation(static_cast<uint32_t>(rec.history().record_size()));
      m.set_generations(m.generation());
    }
    ListFinished(m);
  });
  for (store::StoredJob& s : unfinished) {
    const std::string error = core_.Resume({.job_id = s.job_id, .client_id = s.client_id, .spec_text = s.spec_text,
                                            .checkpoint = s.checkpoint,
                                            .generations = store_.Generations(s.job_id, s.checkpoint_generation),
                                            .elapsed_s = s.elapsed_s, .submitted_unix_ms = s.created_unix_ms});
    if (!error.empty()) EndUnrun(s.job_id, "", tuner::v1::Job::FAILED, "cannot resume: " + error, s.client_id, s.created_unix_ms);
  }
  Perform(core_.TakeActions());
}

void Coordinator::HandleSubmits() {
  // Submissions the store could not take are tried again, in order, twice a second.
  if (!deferred_.empty() && !writes_.Failing() && deferred_retry_.Due(now_.steady)) {
    std::vector<tuner::v1::JobSubmit> again;
    again.swap(deferred_);
    sync_store_error_.clear();
    for (const auto& m : again) {
      if (sync_store_error_.empty()) {
        Accept(m);
      } else {
        deferred_.push_back(m);
      }
    }
  }
  if (store_failing_) return;  // they wait in the reader until the store works
  for (const auto& r : submits_.Take()) {
    const std::optional<transport::Tenant> from = Sender(r.writer, "a submission");
    if (!from) continue;
    if (r.malformed && !r.data.job_id().empty() && !core_.Contains(r.data.job_id()) &&
        !store_.Contains(r.data.job_id())) {
      // The key is readable, the record is not (not protobuf, or text that is not UTF-8): the
      // client is told, under the id it chose, instead of waiting for ever.
      EndUnrun(r.data.job_id(), "", tuner::v1::Job::REJECTED,
               "the submission's record does not parse (a tuner.v1.JobSubmit whose text fields are UTF-8)",
               from->Key());
      continue;
    }
    if (!r.valid) continue;
    if (core_.Contains(r.data.job_id())) continue;  // a repeat of a job we are running
    // From here on the submission's client is the one its partition names, not the one it claims.
    tuner::v1::JobSubmit m = r.data;
    m.set_client_id(from->Key());
    Accept(m);
  }
}

std::optional<transport::Tenant> Coordinator::Sender(const transport::WriterIdentity& w, const char* what) {
  std::optional<transport::Tenant> t = w.known ? transport::TenantOfPartition(w.partition) : std::nullopt;
  if (!t) {
    const std::string who = w.known ? w.participant + " in partition '" + w.partition + "'" : "a writer already gone";
    if (refused_writers_.insert(who + what).second) {
      spdlog::warn("ignoring {} from {}: only a client's or an admin's own partition names its sender", what, who);
    }
    return std::nullopt;
  }
  if (opened_.insert(t->Key()).second) {
    status_.Open(t->Key());
    progress_.Open(t->Key());
    result_.Open(t->Key());
  }
  return t;
}

void Coordinator::EndUnrun(const std::string& id, const std::string& name, JobState state, const std::string& why,
                           const std::string& owner, int64_t submitted_unix_ms) {
  spdlog::warn("job {} {}: {}", id, common::JobStateName(state), why);
  tuner::v1::JobStatus m;
  m.set_job_id(id);
  m.set_owner(owner);
  m.set_name(name);
  m.set_state(state);
  m.set_message(why);
  m.set_finished_unix_ms(NowUnixMs());
  m.set_submitted_unix_ms(submitted_unix_ms > 0 ? submitted_unix_ms : m.finished_unix_ms());
  ListFinished(m);
  writes_.Post([id, state, why](store::JobStore& s) { s.Finish(id, state, why, "", 0); });
}

void Coordinator::Accept(const tuner::v1::JobSubmit& m) {
  if (m.job_id().empty()) return;
  if (m.spec_text().size() > options_.max_submission_bytes && !store_.Contains(m.job_id())) {
    EndUnrun(m.job_id(), "", tuner::v1::Job::REJECTED,
             "the job text is " + std::to_string(m.spec_text().size()) + " bytes, beyond the coordinator's limit of " +
                 std::to_string(options_.max_submission_bytes) + " (--max-submission-bytes)",
             m.client_id());
    return;
  }
  const int own = core_.ActiveOf(m.client_id());
  if (own >= options_.max_jobs_per_client && !store_.Contains(m.job_id())) {
    EndUnrun(m.job_id(), "", tuner::v1::Job::REJECTED,
             "client " + m.client_id() + " has " + std::to_string(own) + " jobs queued or running, its limit " +
                 "(--max-jobs-per-client " + std::to_string(options_.max_jobs_per_client) + "); submit it again later",
             m.client_id());
    return;
  }
  const int active = core_.Active();
  if (active >= options_.max_active_jobs && !store_.Contains(m.job_id())) {
    EndUnrun(m.job_id(), "", tuner::v1::Job::REJECTED, "the coordinator has " + std::to_string(active) +
                             " jobs queued or running, its limit (--max-jobs " +
                             std::to_string(options_.max_active_jobs) + "); submit it again later",
             m.client_id());
    return;
  }
  try {
    if (!store_.Insert(m.job_id(), m.client_id(), m.spec_text(), tuner::v1::Job::QUEUED, "")) {
      return;  // already known: finished earlier, or a duplicate submission
    }
  } catch (const std::exception& e) {
    // Not accepted until it is stored: the submission waits, and nothing else is accepted.
    sync_store_error_ = e.what();
    deferred_.push_back(m);
    return;
  }
  std::string name;
  const std::string error = core_.Submit(m.job_id(), m.client_id(), m.spec_text(), now_, &name);
  if (!error.empty()) EndUnrun(m.job_id(), name, tuner::v1::Job::REJECTED, error, m.client_id());
}

void Coordinator::PublishSpec(const std::string& job_id) {
  tuner::v1::JobSpecRecord s;
  s.set_job_id(job_id);
  *s.mutable_spec() = core_.SpecOf(job_id);
  s.set_fingerprint(core_.FingerprintOf(job_id));
  Publish("job spec", specs_, spec_to_resend_, job_id, s);
}

bool Coordinator::Send(const char* what, const std::function<void()>& write) {
  try {
    if (options_.fail_writes > 0 && ++injected_failures_[what] <= options_.fail_writes) {
      throw std::runtime_error("injected failure (--fail-writes)");
    }
    write();
    if (failing_writes_.erase(what)) spdlog::info("{} writes succeed again", what);
    return true;
  } catch (const std::exception& e) {
    if (failing_writes_.insert(what).second) spdlog::error("cannot write a {} sample ({}); trying again", what, e.what());
    return false;
  }
}

void Coordinator::Resend() {
  // Copies: a write that fails again puts its sample back.
  for (const auto& [id, m] : std::map(spec_to_resend_)) Publish("job spec", specs_, spec_to_resend_, id, m);
  for (const auto& [id, m] : std::map(status_to_resend_)) PublishStatus(m);
  for (const auto& [id, m] : std::map(progress_to_resend_)) Publish("progress", progress_, progress_to_resend_, id, m);
  for (const auto& [id, m] : std::map(gone_to_resend_)) PublishGone(m);
}

void Coordinator::WatchStore() {
  const bool failing = writes_.Failing() || !sync_store_error_.empty();
  const std::string error = sync_store_error_.empty() ? writes_.LastError() : sync_store_error_;
  core_.StoreHealth(failing, error, now_);
  if (failing == store_failing_) return;
  store_failing_ = failing;
  if (failing) {
    spdlog::error("job store {} cannot be written ({}): accepting no job and starting no generation until it can",
                  options_.store_path, error);
  } else {
    spdlog::info("job store {} is written again: going on", options_.store_path);
  }
  Perform(core_.TakeActions());
}

void Coordinator::PublishStored() {
  for (auto it = unpublished_.begin(); it != unpublished_.end();) {
    if (!it->stored->load() || !Send("result", [&] { result_.Write(*it->record); })) {
      ++it;
      continue;
    }
    const std::string id = it->job_id;
    core_.Published(id);
    tuner::v1::JobStatus final_status = core_.Status(id, now_);
    if (final_status.state() != it->record->state()) {  // the replay refused the result (ConfirmBest)
      final_status.set_state(it->record->state());
      final_status.set_message(it->record->reason());
    }
    ListFinished(final_status);
    tuner::v1::JobSpecRecord key;
    key.set_job_id(id);
    Send("job spec", [&] { specs_.Dispose(key); });
    served_.Served(id, now_.steady);
    retiring_.push_back(id);
    it = unpublished_.erase(it);
  }
}

void Coordinator::RetireFinished() {
  for (auto it = retiring_.begin(); it != retiring_.end();) {
    if (status_to_resend_.count(*it) || spec_to_resend_.count(*it) || progress_to_resend_.count(*it)) {
      ++it;
      continue;
    }
    // The job's last progress sample and its disposed spec leave the writers' histories too (the
    // result carries the whole history): nothing of a finished job stays but its listed status.
    tuner::v1::Progress progress_key;
    progress_key.set_job_id(*it);
    Send("progress", [&] { progress_.Unregister(progress_key); });
    tuner::v1::JobSpecRecord spec_key;
    spec_key.set_job_id(*it);
    Send("job spec", [&] { specs_.Unregister(spec_key); });
    core_.Remove(*it);
    it = retiring_.erase(it);
    ++retired_since_trim_;
  }
  // What finished jobs held goes back to the system, not only to the allocator: a coordinator
  // that has run thousands of jobs is as small as one that has run a few. At most once a second.
  if (retired_since_trim_ > 0 && trim_.Due(now_.steady)) {
    malloc_trim(0);
    retired_since_trim_ = 0;
  }
}

void Coordinator::ListFinished(const tuner::v1::JobStatus& m) {
  PublishStatus(m);
  listed_finished_.push_back(m.job_id());
  while (listed_finished_.size() > static_cast<size_t>(std::max(0, options_.max_listed_finished))) {
    const std::string old = listed_finished_.front();
    listed_finished_.pop_front();
    tuner::v1::JobStatus key;
    key.set_job_id(old);
    Send("status", [&] { status_.Unregister(key); });
  }
}

void Coordinator::Serve(const std::string& job_id, const std::optional<transport::Tenant>& asker) {
  // A client reads its own jobs' results only; a monitor (asker nullopt) or an admin any job's.
  auto may_read = [&](const std::string& owner) {
    if (!asker || asker->role != transport::Role::kClient || asker->Key() == owner) return true;
    if (refused_writers_.insert(asker->Key() + " asks for " + job_id).second) {
      spdlog::warn("{} asked for the result of job {}, which {} owns: refused", asker->Key(), job_id,
                   owner.empty() ? "no client" : owner);
    }
    return false;
  };
  if (served_.Has(job_id)) {
    // Still on the topic: a late reader gets it from history, and its linger starts again.
    const std::string* owner = result_.OwnerOf(job_id);
    if (may_read(owner ? *owner : "")) served_.Renew(job_id, now_.steady);
    return;
  }
  std::optional<store::StoredJob> s;
  try {
    s = store_.Load(job_id);
  } catch (const std::exception& e) {
    spdlog::warn("result of job {} cannot be read from the store: {}", job_id, e.what());
    return;
  }
  if (!s || !may_read(s->client_id)) return;
  tuner::v1::JobRecord rec;
  if (s->result.empty() || !rec.ParseFromString(s->result)) return;  // unknown, rejected or unfinished
  rec.set_owner(s->client_id);  // (a record stored before owners were recorded has none)
  if (Send("result", [&] { result_.Write(rec); })) served_.Served(job_id, now_.steady);
}

void Coordinator::HandleResultRequests() {
  for (const auto& r : result_requests_.Take()) {
    // A request for no job is a client's hello (Sender opens its partition's writers).
    const std::optional<transport::Tenant> from = Sender(r.writer, "a result request");
    // A running job's result goes out once stored.
    if (from && r.valid && !r.data.job_id().empty() && !core_.Contains(r.data.job_id())) Serve(r.data.job_id(), from);
  }
  for (const auto& r : monitor_requests_.Take()) {
    if (r.valid && !r.data.job_id().empty() && !core_.Contains(r.data.job_id())) Serve(r.data.job_id(), std::nullopt);
  }
}

void Coordinator::ExpireServed() {
  if (!expiry_.Due(now_.steady)) return;
  for (const std::string& id : served_.Expire(now_.steady)) {
    tuner::v1::JobRecord key;
    key.set_job_id(id);
    // Unregistered, the result leaves the writer's history (and this process's memory); readers
    // that have it keep it.
    Send("result", [&] { result_.Unregister(key); });
  }
}

void Coordinator::HandleControls() {
  for (const auto& r : controls_.Take()) {
    const std::optional<transport::Tenant> from = Sender(r.writer, "a cancel");
    if (!from || !r.valid || r.data.command() != tuner::v1::JobControl::CANCEL) continue;
    const std::string* owner = core_.OwnerOf(r.data.job_id());
    if (owner == nullptr) continue;  // finished, or never known: nothing to cancel
    // A job is cancelled by its owner or by an admin; anyone else is refused (and logged).
    if (from->role != transport::Role::kAdmin && from->Key() != *owner) {
      spdlog::warn("{} may not cancel job {}, which {} owns: refused", from->Key(), r.data.job_id(), *owner);
      continue;
    }
    if (from->Key() != *owner) spdlog::info("job {} of {} cancelled by {}", r.data.job_id(), *owner, from->Key());
    core_.Cancel(r.data.job_id());
  }
}

// ---- workers -----------------------------------------------------------------------------

bool Coordinator::FromWorkerPartition(const transport::WriterIdentity& w, const std::string& worker_id,
                                      const char* what) {
  if (w.known && w.partition == WorkerPartition(worker_id)) return true;
  const std::string who = w.known ? w.participant + " in partition '" + w.partition + "'" : "a writer already gone";
  if (refused_writers_.insert(who + what).second) {
    spdlog::warn("ignoring {} for worker {} from {}: only the worker's own partition counts", what, worker_id, who);
  }
  return false;
}

void Coordinator::HandleWorkers() {
  for (const auto& r : worker_info_.Take()) {
    const std::string& id = r.data.worker_id();
    if (!FromWorkerPartition(r.writer, id, "a presence sample")) continue;
    if (r.valid && r.state == transport::InstanceState::kAlive) {
      const bool compatible =
          r.data.build() == tuning::BuildFingerprint() && r.data.wire_revision() == transport::kWireRevision;
      const Dispatcher::Announcement a =
          core_.dispatch().Announced(id, r.writer.participant, r.data.threads(), r.data.capacity(), compatible);
      if (a.kind == Dispatcher::Announcement::Kind::kRestarted) {
        spdlog::warn("worker {} restarted (new participant {}); reassigning its {} requests", id,
                     r.writer.participant, a.lost);
      }
      if (a.kind == Dispatcher::Announcement::Kind::kNew) {
        if (!compatible) {
          spdlog::warn("worker {} scores with build {} over wire revision {}, this coordinator with {} over {}: it "
                       "gets no work",
                       id, r.data.build().empty() ? "(none announced)" : r.data.build(), r.data.wire_revision(),
                       tuning::BuildFingerprint(), transport::kWireRevision);
        }
        // Directed delivery: a publisher in the worker's own partition reaches only it.
        WorkerLink link;
        link.writer = std::make_unique<transport::Writer<tuner::v1::EvalRequest>>(domain_, WorkerPartition(id));
        spdlog::info("worker {} joined ({}, {} threads, capacity {})", id, r.data.host(), r.data.threads(),
                     r.data.capacity());
        links_[id] = std::move(link);
        gone_to_resend_.erase(id);  // back before its departure could be told
      }
      links_[id].info = r.data;
      if (a.now_leaving) spdlog::info("worker {} is shutting down", id);
      PublishWorkers(true);
      continue;
    }
    if (r.state == transport::InstanceState::kAlive) continue;
    // A worker that leaves cleanly announces it (capacity 0) and disposes its presence; one that
    // dies shows up as "no writers" when its lease expires.
    const bool leaving = core_.dispatch().workers().count(id) && core_.dispatch().workers().at(id).leaving;
    size_t lost = 0;
    if (!core_.dispatch().Left(id, r.writer.participant, r.state == transport::InstanceState::kDisposed, &lost)) {
      continue;  // unknown, or an earlier incarnation's end
    }
    const bool clean = leaving || r.state == transport::InstanceState::kDisposed;
    spdlog::warn("worker {} left ({}); reassigning its {} requests", id, clean ? "clean exit" : "lost, lease expired",
                 lost);
    tuner::v1::WorkerStatus gone;
    gone.set_worker_id(id);
    gone.set_host(links_[id].info.host());
    gone.set_alive(false);
    PublishGone(gone);
    links_.erase(id);
  }
  for (const auto& [id, w] : core_.dispatch().workers()) {
    if (!w.matched && links_.at(id).writer->MatchedReaders() > 0) {
      core_.dispatch().Matched(id);
      PublishWorkers(true);
    }
  }
}

void Coordinator::PublishWorkers(bool force) {
  if (force) {
    worker_publish_.Restart(now_.steady);  // the next periodic list follows this one by the interval
  } else if (!worker_publish_.Due(now_.steady)) {
    return;
  }
  for (const auto& [id, w] : core_.dispatch().workers()) {
    if (!w.matched) continue;  // listed once requests can reach it
    const tuner::v1::WorkerInfo& info = links_.at(id).info;
    tuner::v1::WorkerStatus m;
    m.set_worker_id(id);
    m.set_host(info.host());
    m.set_threads(info.threads());
    m.set_credited_threads(w.threads);
    m.set_capacity(w.capacity);
    if (!w.quarantined.empty()) m.set_quarantined(w.quarantined + " [certificate " + transport::WorkerSubject(id) + "]");
    m.set_in_flight(static_cast<uint32_t>(w.in_flight));
    m.set_alive(true);
    m.set_evaluated(w.evaluated);
    m.set_build(info.build());
    m.set_compatible(w.compatible);
    Send("worker status", [&] { worker_status_.Write(m); });
  }
}

void Coordinator::HandleResults() {
  for (const auto& r : results_.Take()) {
    if (!r.valid) continue;
    const tuner::v1::EvalResult& m = r.data;
    const Dispatcher::Request* sent = core_.dispatch().FindRequest(m.request_id());
    if (!sent || sent->worker != m.worker_id()) continue;  // late, duplicate, from before a restart, misaddressed
    // The claim in the message is the sender's to choose; what counts is who wrote it: a writer in
    // the addressed worker's partition, of the participant that announced that worker.
    if (!FromWorkerPartition(r.writer, m.worker_id(), "a result")) continue;
    const bool handed_back = m.status() == tuner::v1::EvalResult::HANDED_BACK;
    bool ok = m.status() == tuner::v1::EvalResult::OK &&
              std::equal(m.index().begin(), m.index().end(), sent->index.begin(), sent->index.end()) &&
              static_cast<size_t>(m.scores_size()) == sent->index.size();
    for (int k = 0; ok && k < m.scores_size(); ++k) ok = tuner::v1::CandidateScore::Status_IsValid(m.scores(k).status());
    std::string failure;
    if (!handed_back && !ok) {
      failure = m.status() == tuner::v1::EvalResult::OK ? "malformed result" : m.error();
      if (failure.empty()) failure = "failed without a reason";
    }
    std::vector<optim::Evaluation> scores;
    if (ok) {
      scores.reserve(static_cast<size_t>(m.scores_size()));
      for (const tuner::v1::CandidateScore& e : m.scores()) scores.push_back(transport::ScoreOf(e));
    }
    const Dispatcher::Outcome o = core_.Answered(m.request_id(), m.worker_id(), r.writer.participant, handed_back,
                                                 failure, m.eval_seconds(), scores);
    if (o.kind == Dispatcher::Outcome::Kind::kWrongParticipant) {
      if (refused_writers_.insert(r.writer.participant + " result").second) {
        spdlog::warn("ignoring results for worker {} from participant {}, which is not the one that announced it",
                     m.worker_id(), r.writer.participant);
      }
      continue;
    }
    if (o.answered_again) spdlog::info("worker {} answers again", m.worker_id());
    if (o.kind == Dispatcher::Outcome::Kind::kFailed) {
      spdlog::warn("worker {} could not evaluate request {} of job {}: {}", m.worker_id(), m.request_id(), o.request.job,
                   failure);
      continue;
    }
  }
}

// ---- the core's actions ------------------------------------------------------------------

void Coordinator::Perform(CoordinatorCore::Actions&& a) {
  for (const std::string& w : a.hung) {
    spdlog::warn("worker {} did not answer a request in time: no more work for it until it answers", w);
  }
  for (const CoordinatorCore::Quarantined& q : a.quarantined) {
    // Named by what is known of it: a worker that left already is named by its id alone.
    const auto link = links_.find(q.worker);
    const auto known = core_.dispatch().workers().find(q.worker);
    std::string where = " (certificate " + transport::WorkerSubject(q.worker) + " under DDS Security";
    if (link != links_.end() && known != core_.dispatch().workers().end()) {
      where += ", host " + link->second.info.host() + ", participant " + known->second.participant;
    }
    where += ")";
    spdlog::error("worker {}{} quarantined: {}", q.worker, where, q.why);
  }
  if (!a.quarantined.empty()) PublishWorkers(true);
  for (const std::string& id : a.specs) PublishSpec(id);
  // Requests before statuses, progress and store posts: a worker waits on them.
  for (size_t k = 0; k < a.requests.size(); ++k) {
    if (SendRequest(a.requests[k])) continue;
    // This one and the rest go back: they are chosen again on the next turn.
    for (size_t r = k; r < a.requests.size(); ++r) core_.dispatch().Unsent(a.requests[r]);
    break;
  }
  for (const tuner::v1::JobStatus& m : a.statuses) PublishStatus(m);
  for (const tuner::v1::Progress& p : a.progress) Publish("progress", progress_, progress_to_resend_, p.job_id(), p);
  for (CoordinatorCore::StoreWrite& w : a.store) {
    if (auto* c = std::get_if<CoordinatorCore::SaveCheckpoint>(&w)) {
      writes_.Post([c = std::move(*c)](store::JobStore& s) {
        s.Checkpoint(c.job_id, c.generation, c.state, c.records, c.elapsed_s);
      });
    } else if (auto* st = std::get_if<CoordinatorCore::SaveState>(&w)) {
      writes_.Post([st = std::move(*st)](store::JobStore& s) { s.SetState(st.job_id, st.state, st.message); });
    } else {
      auto& r = std::get<CoordinatorCore::SaveResult>(w);
      // The result and the final status go out once the store holds them (PublishStored): a
      // result is never published that a restart could not give again.
      Unpublished u{r.record.job_id(), std::make_shared<tuner::v1::JobRecord>(std::move(r.record)),
                    std::make_shared<std::atomic<bool>>(false)};
      // The detailed metrics are added here, off the event thread; the event thread does not touch
      // the record again until `stored` says the store has it.
      writes_.Post([rec = u.record, job = std::move(r.job), elapsed = r.elapsed_s, stored = u.stored](store::JobStore& s) {
        // A failure here must not fail the store write (which would be retried, and would pause
        // every job): the result is stored without its detailed metrics, saying why.
        // The coordinator's own replay of the best must agree with the workers' (service/core.h).
        if (job) ConfirmBest(*job, *rec);
        if (job && rec->metrics().values_size() == 0 && rec->metrics_text().empty()) {
          try {
            report::AddJobMetrics(*job, *rec);
          } catch (const std::exception& e) {
            spdlog::error("job {}: its detailed metrics cannot be computed: {}", rec->job_id(), e.what());
            rec->set_metrics_text(std::string("detailed metrics unavailable: ") + e.what() + "\n");
          }
        }
        s.Finish(rec->job_id(), rec->state(), rec->reason(), rec->SerializeAsString(), elapsed);
        stored->store(true);
      });
      unpublished_.push_back(std::move(u));
    }
  }
}

bool Coordinator::SendRequest(const Dispatcher::Request& req) {
  tuner::v1::EvalRequest msg;
  msg.set_worker_id(req.worker);
  msg.set_request_id(req.id);
  msg.set_job_id(req.job);
  msg.set_generation(req.generation);
  msg.mutable_index()->Add(req.index.begin(), req.index.end());
  msg.set_attempt(req.attempt);
  for (const optim::Vector* x : core_.Payload(req)) msg.mutable_x()->Add(x->begin(), x->end());
  try {
    links_.at(req.worker).writer->Write(msg);
    return true;
  } catch (const transport::Error& e) {
    spdlog::error("sending request {} to {}: {}", req.id, req.worker, e.what());
    return false;
  }
}

}  // namespace service
