#include "service/coordinator.h"

#include <spdlog/spdlog.h>

#include <malloc.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <thread>
#include <tuple>

#include "common/check.h"
#include "jobspec/jobspec.h"
#include "report/report.h"
#include "service/convert.h"
#include "store.pb.h"
#include "tuning/fingerprint.h"

namespace service {
namespace {
int64_t NowUnixMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}
}  // namespace

using transport::JobState;

Coordinator::Coordinator(const CoordinatorOptions& options)
    : options_(options),
      domain_(options.domain_id),
      presence_(domain_),
      peers_(domain_),
      // The domain is claimed before the store is opened: a coordinator that must not serve never
      // touches a store (which may be the running coordinator's own file).
      store_((ClaimDomain(), options.store_path)),
      writes_(store_, [](const std::string& e) { spdlog::error("job store write failed: {}", e); }),
      submits_(domain_),
      controls_(domain_),
      result_requests_(domain_),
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
      wake_(domain_) {
  waitset_.Attach(wake_.handle());
  waitset_.Attach(submits_.condition());
  waitset_.Attach(controls_.condition());
  waitset_.Attach(result_requests_.condition());
  waitset_.Attach(results_.condition());
  waitset_.Attach(worker_info_.condition());
  // Request ids are unique across restarts, so a reply to a request of an earlier coordinator
  // is recognised as unknown and ignored.
  next_request_ = static_cast<uint64_t>(std::chrono::duration_cast<std::chrono::microseconds>(
                                            std::chrono::system_clock::now().time_since_epoch())
                                            .count())
                  << 4;
  Restore();
}

Coordinator::~Coordinator() { writes_.Flush(); }

void Coordinator::Run(const std::atomic<bool>& stop) {
  spdlog::info("coordinator serving on domain {} (store {})", options_.domain_id, options_.store_path);
  while (!stop.load()) {
    waitset_.Wait(options_.tick);
    // Peers are looked at a few times a second, not on every wake-up of the event loop.
    const transport::CoordinatorInfoMsg* o = nullptr;
    if (Clock::now() - last_peer_check_ >= std::chrono::milliseconds(100)) {
      last_peer_check_ = Clock::now();
      o = OlderPeer();
    }
    if (o != nullptr) {
      // Two coordinators met after all (a partition healed, or both started unseen): the younger
      // gives way before it publishes another status or result, and its store keeps its jobs.
      throw std::runtime_error("coordinator " + o->coordinator_id + " (" + o->host + ", pid " + std::to_string(o->pid) +
                               ") started earlier and serves this domain too: stopping");
    }
    WatchStore();
    HandleWorkers();
    HandleSubmits();
    HandleControls();
    HandleResults();
    CheckDeadlines();
    AdvanceJobs();
    Dispatch();
    PublishStored();
    Resend();
    RetireFinished();
    HandleResultRequests();
    ExpireServed();
    PublishWorkers(false);
  }
  spdlog::info("coordinator stopping");
}

double Coordinator::Elapsed(const Job& j) const {
  if (!j.started_running) return j.elapsed_before_s;
  return j.elapsed_before_s + std::chrono::duration<double>(Clock::now() - j.started).count();
}

// ---- one coordinator per domain --------------------------------------------------------------

const transport::CoordinatorInfoMsg* Coordinator::OlderPeer() {
  for (const auto& r : peers_.Take()) {
    if (r.data.coordinator_id == me_.coordinator_id) continue;
    if (r.valid && r.state == transport::InstanceState::kAlive) {
      peer_map_[r.data.coordinator_id] = r.data;
    } else if (r.state != transport::InstanceState::kAlive) {
      peer_map_.erase(r.data.coordinator_id);
    }
  }
  for (const auto& [id, p] : peer_map_) {
    if (std::tie(p.started_unix_ms, p.coordinator_id) < std::tie(me_.started_unix_ms, me_.coordinator_id)) return &p;
  }
  return nullptr;
}

void Coordinator::ClaimDomain() {
  char host[256] = {0};
  if (gethostname(host, sizeof host - 1) != 0) std::snprintf(host, sizeof host, "unknown");
  std::random_device rd;
  me_.host = host;
  me_.pid = static_cast<int32_t>(getpid());
  me_.coordinator_id = me_.host + "-" + std::to_string(me_.pid) + "-" + std::to_string(rd() % 1000000);
  me_.started_unix_ms = NowUnixMs();
  me_.store = options_.store_path;
  presence_.Write(me_);
  const auto start = Clock::now();
  bool told = false;
  for (;;) {
    const transport::CoordinatorInfoMsg* older = OlderPeer();
    const auto waited = Clock::now() - start;
    if (!older && waited >= options_.probe) return;
    if (older) {
      if (waited >= options_.standby) {
        throw std::runtime_error("another coordinator serves DDS domain " + std::to_string(options_.domain_id) + ": " +
                                 older->coordinator_id + " on " + older->host + ", pid " + std::to_string(older->pid) +
                                 ", store " + older->store + "; stop it or use another domain");
      }
      if (!told) {
        spdlog::warn("coordinator {} on {} (pid {}) serves this domain; waiting up to {} ms for it to go",
                     older->coordinator_id, older->host, older->pid, options_.standby.count());
        told = true;
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

// ---- jobs arriving ---------------------------------------------------------------------------

void Coordinator::Restore() {
  // One pass over the store: a finished job only republishes its status (its result is read
  // again when a client asks for it); an unfinished one is resumed. Finished jobs are not held.
  std::vector<store::StoredJob> unfinished;
  store_.ForEach([&](store::StoredJob& s) {
    const JobState st = static_cast<JobState>(s.state);
    if (!transport::IsTerminal(st)) {
      unfinished.push_back(std::move(s));
      return;
    }
    transport::JobStatusMsg m;
    m.job_id = s.job_id;
    m.state = st;
    m.message = s.message;
    m.submitted_unix_ms = s.created_unix_ms;
    m.finished_unix_ms = s.updated_unix_ms;
    tuner::v1::JobRecord rec;
    if (!s.result.empty() && rec.ParseFromString(s.result)) {
      m.name = rec.name();
      m.evaluations = rec.evaluations();
      m.best_f = rec.best_f();
      m.elapsed_s = rec.elapsed_s();
      m.generation = m.generations = static_cast<uint32_t>(rec.history().record_size());
    }
    Send("status", [&] { status_.Write(m); });
    ListFinished(s.job_id);
  });
  for (store::StoredJob& s : unfinished) {
    s.generations = store_.Generations(s.job_id, s.checkpoint_generation);
    auto j = std::make_unique<Job>();
    j->id = s.job_id;
    j->client = s.client_id;
    j->spec_text = s.spec_text;
    try {
      j->pb = jobspec::ParseJobText(s.spec_text, s.job_id);
      j->job = std::make_unique<tuning::TuningJob>(jobspec::ToTuningJob(j->pb, options_.limits));
      j->fingerprint = tuning::JobFingerprint(*j->job);
      j->opt = std::make_unique<optim::Optimizer>(j->job->optimizer, j->job->space.FreeLower(),
                                                  j->job->space.FreeUpper());
      if (!s.checkpoint.empty()) {
        optim::OptimizerState state = jobspec::DecodeState(s.checkpoint);
        state.awaiting_results = false;  // checkpoints are taken between generations
        j->opt->Restore(state);
      }
      for (const std::string& bytes : s.generations) {
        tuner::v1::GenerationRecord r;
        if (!r.ParseFromString(bytes)) throw std::runtime_error("a stored generation record does not parse");
        j->history.push_back(FromRecord(r));
      }
    } catch (const std::exception& e) {
      spdlog::error("job {} cannot be resumed: {}", s.job_id, e.what());
      writes_.Post([id = s.job_id, why = std::string("cannot resume: ") + e.what()](store::JobStore& st) {
        st.Finish(id, static_cast<int>(JobState::kFailed), why, "", 0);
      });
      transport::JobStatusMsg m;
      m.job_id = s.job_id;
      m.state = JobState::kFailed;
      m.message = std::string("cannot resume: ") + e.what();
      Send("status", [&] { status_.Write(m); });
      ListFinished(s.job_id);
      continue;
    }
    j->elapsed_before_s = s.elapsed_s;
    j->submitted_unix_ms = s.created_unix_ms;
    j->state = JobState::kQueued;
    j->message = "resumed at generation " + std::to_string(j->opt->generation());
    spdlog::info("job {} resumed at generation {}", j->id, j->opt->generation());
    PublishSpec(*j);
    PublishStatus(*j);
    job_order_.push_back(j->id);
    jobs_[j->id] = std::move(j);
  }
}

void Coordinator::HandleSubmits() {
  // Submissions the store could not take are tried again, in order, twice a second.
  if (!deferred_.empty() && !writes_.Failing() && Clock::now() - last_deferred_try_ >= std::chrono::milliseconds(500)) {
    last_deferred_try_ = Clock::now();
    std::vector<transport::JobSubmitMsg> again;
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
    if (!r.valid) continue;
    if (jobs_.count(r.data.job_id)) continue;  // a repeat of a job we are running
    Accept(r.data);
  }
}

void Coordinator::Reject(const std::string& id, const std::string& name, const std::string& why) {
  spdlog::warn("job {} rejected: {}", id, why);
  transport::JobStatusMsg m;
  m.job_id = id;
  m.name = name;
  m.state = JobState::kRejected;
  m.message = why;
  m.submitted_unix_ms = m.finished_unix_ms = NowUnixMs();
  Send("status", [&] { status_.Write(m); });
  ListFinished(id);
  writes_.Post([id, why](store::JobStore& s) { s.Finish(id, static_cast<int>(JobState::kRejected), why, "", 0); });
}

void Coordinator::Accept(const transport::JobSubmitMsg& m) {
  if (m.job_id.empty()) return;
  int active = 0;
  for (const auto& [id, j] : jobs_) active += transport::IsTerminal(j->state) ? 0 : 1;
  if (active >= options_.max_active_jobs && !store_.Contains(m.job_id)) {
    Reject(m.job_id, "", "the coordinator has " + std::to_string(active) +
                             " jobs queued or running, its limit (--max-jobs " +
                             std::to_string(options_.max_active_jobs) + "); submit it again later");
    return;
  }
  try {
    if (!store_.Insert(m.job_id, m.client_id, m.spec_text, static_cast<int>(JobState::kQueued), "")) {
      return;  // already known: finished earlier, or a duplicate submission
    }
  } catch (const std::exception& e) {
    // Not accepted until it is stored: the submission waits, and nothing else is accepted.
    sync_store_error_ = e.what();
    deferred_.push_back(m);
    return;
  }
  auto j = std::make_unique<Job>();
  j->id = m.job_id;
  j->client = m.client_id;
  j->spec_text = m.spec_text;
  j->submitted_unix_ms = NowUnixMs();
  try {
    j->pb = jobspec::ParseJobText(m.spec_text, "job " + m.job_id);
    j->job = std::make_unique<tuning::TuningJob>(jobspec::ToTuningJob(j->pb, options_.limits));
    j->fingerprint = tuning::JobFingerprint(*j->job);
    j->opt = std::make_unique<optim::Optimizer>(j->job->optimizer, j->job->space.FreeLower(),
                                                j->job->space.FreeUpper());
  } catch (const std::exception& e) {
    Reject(m.job_id, j->pb.name(), e.what());
    return;
  }
  spdlog::info("job {} ({}) accepted from {}: {} x {} {}", j->id, j->job->name, m.client_id,
               j->job->optimizer.population, j->job->optimizer.generations,
               optim::AlgorithmName(j->job->optimizer.algorithm));
  PublishSpec(*j);
  PublishStatus(*j);
  job_order_.push_back(j->id);
  jobs_[j->id] = std::move(j);
}

void Coordinator::PublishSpec(Job& j) {
  transport::JobSpecMsg s;
  s.job_id = j.id;
  s.spec = j.pb.SerializeAsString();
  s.fingerprint = j.fingerprint;
  if (Send("job spec", [&] { specs_.Write(s); })) {
    spec_to_resend_.erase(j.id);
  } else {
    spec_to_resend_.insert(j.id);
  }
}

void Coordinator::PublishStatus(Job& j) {
  j.last_status = Clock::now();
  transport::JobStatusMsg m;
  m.job_id = j.id;
  m.name = j.job ? j.job->name : "";
  m.state = j.state;
  m.message = j.message;
  if (j.opt) {
    m.generation = static_cast<uint32_t>(j.opt->generation());
    m.generations = static_cast<uint32_t>(j.job->optimizer.generations);
    m.evaluations = j.opt->evaluations();
    if (const optim::Member* b = j.opt->Best()) m.best_f = b->eval.f;
    m.algorithm = optim::AlgorithmName(j.job->optimizer.algorithm);
  }
  m.elapsed_s = Elapsed(j);
  m.submitted_unix_ms = j.submitted_unix_ms;
  m.finished_unix_ms = j.finished_unix_ms;
  m.evals_per_s = m.elapsed_s > 0 ? static_cast<double>(m.evaluations) / m.elapsed_s : 0;
  if (store_failing_ && (!transport::IsTerminal(j.state) || j.unpublished)) {
    m.state = JobState::kPaused;
    m.message = "paused: the job store cannot be written (" +
                (sync_store_error_.empty() ? writes_.LastError() : sync_store_error_) + "); resumes when it can";
  }
  if (Send("status", [&] { status_.Write(m); })) {
    status_to_resend_.erase(j.id);
  } else {
    status_to_resend_.insert(j.id);
  }
}

bool Coordinator::Send(const char* what, const std::function<void()>& write) {
  try {
    write();
    if (failing_writes_.erase(what)) spdlog::info("{} writes succeed again", what);
    return true;
  } catch (const std::exception& e) {
    if (failing_writes_.insert(what).second) spdlog::error("cannot write a {} sample ({}); trying again", what, e.what());
    return false;
  }
}

void Coordinator::Resend() {
  // Copies: a write that fails again puts its job back in the set.
  for (const std::string& id : std::set<std::string>(spec_to_resend_)) PublishSpec(*jobs_.at(id));
  for (const std::string& id : std::set<std::string>(status_to_resend_)) PublishStatus(*jobs_.at(id));
}

void Coordinator::WatchStore() {
  const bool failing = writes_.Failing() || !sync_store_error_.empty();
  if (failing == store_failing_) return;
  store_failing_ = failing;
  if (failing) {
    spdlog::error("job store {} cannot be written ({}): accepting no job and starting no generation until it can",
                  options_.store_path, sync_store_error_.empty() ? writes_.LastError() : sync_store_error_);
  } else {
    spdlog::info("job store {} is written again: going on", options_.store_path);
  }
  for (auto& [id, j] : jobs_) {
    if (!transport::IsTerminal(j->state) || j->unpublished) PublishStatus(*j);
  }
}

void Coordinator::PublishStored() {
  for (auto it = unpublished_.begin(); it != unpublished_.end();) {
    auto jit = jobs_.find(*it);
    if (jit == jobs_.end() || !jit->second->unpublished) {
      it = unpublished_.erase(it);
      continue;
    }
    Job& j = *jit->second;
    if (!j.stored->load()) {
      ++it;
      continue;
    }
    if (!Send("result", [&] { result_.Write(*j.unpublished); })) {
      ++it;
      continue;
    }
    j.unpublished.reset();
    PublishStatus(j);
    transport::JobSpecMsg key;
    key.job_id = j.id;
    Send("job spec", [&] { specs_.Dispose(key); });
    served_[j.id] = Clock::now() + options_.result_linger;
    ListFinished(j.id);
    retiring_.push_back(j.id);
    it = unpublished_.erase(it);
  }
}

void Coordinator::RetireFinished() {
  for (auto it = retiring_.begin(); it != retiring_.end();) {
    if (status_to_resend_.count(*it) || spec_to_resend_.count(*it)) {
      ++it;
      continue;
    }
    // The job's last progress sample and its disposed spec leave the writers' histories too (the
    // result carries the whole history): nothing of a finished job stays but its listed status.
    transport::ProgressMsg progress_key;
    progress_key.job_id = *it;
    Send("progress", [&] { progress_.Unregister(progress_key); });
    transport::JobSpecMsg spec_key;
    spec_key.job_id = *it;
    Send("job spec", [&] { specs_.Unregister(spec_key); });
    jobs_.erase(*it);
    it = retiring_.erase(it);
    ++retired_since_trim_;
  }
  // What finished jobs held goes back to the system, not only to the allocator: a coordinator
  // that has run thousands of jobs is as small as one that has run a few. At most once a second.
  if (retired_since_trim_ > 0 && Clock::now() - last_trim_ >= std::chrono::seconds(1)) {
    malloc_trim(0);
    retired_since_trim_ = 0;
    last_trim_ = Clock::now();
  }
}

void Coordinator::ListFinished(const std::string& job_id) {
  listed_finished_.push_back(job_id);
  while (listed_finished_.size() > static_cast<size_t>(std::max(0, options_.max_listed_finished))) {
    const std::string old = listed_finished_.front();
    listed_finished_.pop_front();
    transport::JobStatusMsg key;
    key.job_id = old;
    Send("status", [&] { status_.Unregister(key); });
  }
}

void Coordinator::Serve(const std::string& job_id, Clock::time_point now) {
  auto it = served_.find(job_id);
  if (it != served_.end()) {
    it->second = now + options_.result_linger;  // still on the topic: a late reader gets it from history
    return;
  }
  std::optional<store::StoredJob> s;
  try {
    s = store_.Load(job_id);
  } catch (const std::exception& e) {
    spdlog::warn("result of job {} cannot be read from the store: {}", job_id, e.what());
    return;
  }
  tuner::v1::JobRecord rec;
  if (!s || s->result.empty() || !rec.ParseFromString(s->result)) return;  // unknown, rejected or unfinished
  if (Send("result", [&] { result_.Write(FromRecord(rec)); })) served_[job_id] = now + options_.result_linger;
}

void Coordinator::HandleResultRequests() {
  const auto now = Clock::now();
  for (const auto& r : result_requests_.Take()) {
    if (!r.valid || r.data.job_id.empty()) continue;
    if (jobs_.count(r.data.job_id)) continue;  // running, or its result goes out once stored
    Serve(r.data.job_id, now);
  }
}

void Coordinator::ExpireServed() {
  const auto now = Clock::now();
  if (now - last_expiry_ < std::chrono::milliseconds(100)) return;
  last_expiry_ = now;
  auto drop = [&](std::map<std::string, Clock::time_point>::iterator it) {
    transport::JobResultMsg key;
    key.job_id = it->first;
    // Unregistered, the result leaves the writer's history (and this process's memory); readers
    // that have it keep it.
    Send("result", [&] { result_.Unregister(key); });
    return served_.erase(it);
  };
  for (auto it = served_.begin(); it != served_.end();) it = it->second <= now ? drop(it) : std::next(it);
  while (served_.size() > static_cast<size_t>(std::max(1, options_.max_served_results))) {
    auto oldest = std::min_element(served_.begin(), served_.end(),
                                   [](const auto& a, const auto& b) { return a.second < b.second; });
    drop(oldest);
  }
}

void Coordinator::HandleControls() {
  for (const auto& r : controls_.Take()) {
    if (!r.valid || r.data.command != transport::JobCommand::kCancel) continue;
    auto it = jobs_.find(r.data.job_id);
    if (it == jobs_.end() || transport::IsTerminal(it->second->state)) continue;
    spdlog::info("job {} cancelled", r.data.job_id);
    it->second->cancel = true;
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
    const std::string& id = r.data.worker_id;
    if (!FromWorkerPartition(r.writer, id, "a presence sample")) continue;
    if (r.valid && r.state == transport::InstanceState::kAlive) {
      auto it = workers_.find(id);
      if (it != workers_.end() && it->second.participant != r.writer.participant) {
        // The same id from another participant: the worker was restarted (under DDS Security
        // only a holder of the worker's certificate can do that). What the old one had is lost.
        spdlog::warn("worker {} restarted (new participant {}); reassigning its {} requests", id,
                     r.writer.participant, it->second.in_flight);
        std::vector<Request> lost;
        for (const auto& [rid, req] : requests_) {
          if (req.worker == id) lost.push_back(req);
        }
        for (const Request& req : lost) LoseRequest(req, true);
        it->second.participant = r.writer.participant;
        it->second.hung = false;
      }
      if (it == workers_.end()) {
        WorkerRec w;
        w.info = r.data;
        w.participant = r.writer.participant;
        w.compatible = r.data.build == tuning::BuildFingerprint();
        if (!w.compatible) {
          spdlog::warn("worker {} scores with build {}, this coordinator with {}: it gets no work", id,
                       r.data.build.empty() ? "(none announced)" : r.data.build, tuning::BuildFingerprint());
        }
        // Directed delivery: a publisher in the worker's own partition reaches only it.
        w.writer = std::make_unique<transport::Writer<transport::EvalRequestMsg>>(domain_, WorkerPartition(id));
        spdlog::info("worker {} joined ({}, {} threads, capacity {})", id, r.data.host, r.data.threads,
                     r.data.capacity);
        workers_[id] = std::move(w);
      } else {
        it->second.info = r.data;
        it->second.compatible = r.data.build == tuning::BuildFingerprint();
        if (r.data.capacity == 0 && !it->second.leaving) {
          it->second.leaving = true;
          spdlog::info("worker {} is shutting down", id);
        }
      }
      PublishWorkers(true);
      continue;
    }
    if (r.state == transport::InstanceState::kAlive) continue;
    auto it = workers_.find(id);
    if (it == workers_.end()) continue;
    if (it->second.participant != r.writer.participant) continue;  // an earlier incarnation's end
    // A worker that leaves cleanly announces it (capacity 0) and disposes its presence; one that
    // dies shows up as "no writers" when its lease expires.
    const bool clean = it->second.leaving || r.state == transport::InstanceState::kDisposed;
    spdlog::warn("worker {} left ({}); reassigning its {} requests", id, clean ? "clean exit" : "lost, lease expired",
                 it->second.in_flight);
    std::vector<Request> lost;
    for (const auto& [rid, req] : requests_) {
      if (req.worker == id) lost.push_back(req);
    }
    for (const Request& req : lost) LoseRequest(req, !clean);
    for (auto& [jid, job] : jobs_) job->unable.erase(id);  // a worker that returns may be another build
    transport::WorkerStatusMsg gone;
    gone.worker_id = id;
    gone.host = it->second.info.host;
    gone.alive = false;
    Send("worker status", [&] {
      worker_status_.Write(gone);
      worker_status_.Dispose(gone);
    });
    workers_.erase(it);
  }
  for (auto& [id, w] : workers_) {
    if (!w.matched && w.writer->MatchedReaders() > 0) {
      w.matched = true;
      PublishWorkers(true);
    }
  }
}

void Coordinator::PublishWorkers(bool force) {
  const auto now = Clock::now();
  if (!force && now - last_worker_publish_ < std::chrono::milliseconds(500)) return;
  last_worker_publish_ = now;
  for (const auto& [id, w] : workers_) {
    if (!w.matched) continue;  // listed once requests can reach it
    transport::WorkerStatusMsg m;
    m.worker_id = id;
    m.host = w.info.host;
    m.threads = w.info.threads;
    m.capacity = w.info.capacity;
    m.in_flight = static_cast<uint32_t>(w.in_flight);
    m.alive = true;
    m.evaluated = w.evaluated;
    m.build = w.info.build;
    m.compatible = w.compatible;
    Send("worker status", [&] { worker_status_.Write(m); });
  }
}

// A request that will not be answered: its candidates go back to pending, to be sent to another
// worker. Failures reported by workers and losses are counted per candidate, against separate
// limits; past either the job fails, with the reason.
void Coordinator::LoseRequest(const Request& req, bool count, bool failure, const std::string& why) {
  requests_.erase(req.id);
  auto wit = workers_.find(req.worker);
  if (wit != workers_.end()) wit->second.in_flight = std::max(0, wit->second.in_flight - 1);
  auto jit = jobs_.find(req.job);
  if (jit == jobs_.end()) return;
  Job& j = *jit->second;
  if (count) ++(failure ? j.failed_requests : j.lost_requests);
  if (failure) ++j.failure_reasons[why];
  if (!j.batch_open || req.generation != static_cast<uint32_t>(j.opt->generation())) return;
  for (uint32_t i : req.index) {
    Slot& s = j.slots[i];
    if (s.state != Slot::State::kAssigned || s.request != req.id) continue;
    s.state = Slot::State::kPending;
    if (!count || !j.fail_reason.empty()) continue;
    const std::string where = "candidate " + std::to_string(i) + " of generation " + std::to_string(req.generation + 1);
    if (failure && ++s.attempts >= options_.max_attempts) {
      j.fail_reason = where + " could not be evaluated on " + std::to_string(s.attempts) + " attempts; last: " + why;
    } else if (!failure && ++s.losses >= options_.max_losses) {
      j.fail_reason = where + " was lost " + std::to_string(s.losses) +
                      " times with the workers evaluating it (they died, hung or left)";
    }
  }
}

bool Coordinator::Eligible(const WorkerRec& w, const Job& j) const {
  return w.matched && w.compatible && !w.hung && !w.leaving && !j.unable.count(w.info.worker_id);
}

void Coordinator::CheckDeadlines() {
  const auto now = Clock::now();
  std::vector<Request> late;
  for (const auto& [id, req] : requests_) {
    if (now > req.deadline) late.push_back(req);
  }
  for (const Request& req : late) {
    // A worker that accepts work and does not answer is taken out of the rotation until it says
    // something again; what it had goes to the others.
    auto wit = workers_.find(req.worker);
    if (wit != workers_.end() && !wit->second.hung) {
      wit->second.hung = true;
      spdlog::warn("worker {} did not answer request {} in time: no more work for it until it answers", req.worker,
                   req.id);
    }
    LoseRequest(req, true);
  }
}

void Coordinator::HandleResults() {
  for (const auto& r : results_.Take()) {
    if (!r.valid) continue;
    const transport::EvalResultMsg& m = r.data;
    auto rit = requests_.find(m.request_id);
    if (rit == requests_.end()) continue;  // late, duplicate, or from before a restart: ignore
    if (rit->second.worker != m.worker_id) continue;  // not from the worker it was sent to
    // The claim in the message is the sender's to choose; what counts is who wrote it: a writer in
    // the addressed worker's partition, of the participant that announced that worker.
    if (!FromWorkerPartition(r.writer, m.worker_id, "a result")) continue;
    auto owner = workers_.find(m.worker_id);
    if (owner == workers_.end() || owner->second.participant != r.writer.participant) {
      if (refused_writers_.insert(r.writer.participant + " result").second) {
        spdlog::warn("ignoring results for worker {} from participant {}, which is not the one that announced it",
                     m.worker_id, r.writer.participant);
      }
      continue;
    }
    if (owner->second.hung) {
      owner->second.hung = false;
      spdlog::info("worker {} answers again", m.worker_id);
    }
    const Request req = rit->second;
    if (m.status == transport::EvalStatusCode::kHandedBack) {
      LoseRequest(req, false);
      continue;
    }
    auto jit = jobs_.find(req.job);
    bool ok = m.status == transport::EvalStatusCode::kOk && m.index == req.index &&
              m.scores.size() == req.index.size();
    for (size_t k = 0; ok && k < m.scores.size(); ++k) {
      ok = m.scores[k].status >= 0 && m.scores[k].status <= static_cast<int32_t>(optim::EvalStatus::kFailed);
    }
    if (!ok) {
      const std::string why = m.status == transport::EvalStatusCode::kOk ? "malformed result" : m.error;
      spdlog::warn("worker {} could not evaluate request {} of job {}: {}", m.worker_id, m.request_id, req.job, why);
      // What a worker cannot do for a job (its spec is unusable there, a request it cannot read)
      // it will not do on a retry: the job's work goes to the others.
      if (jit != jobs_.end()) jit->second->unable[m.worker_id] = why;
      LoseRequest(req, true, true, why);
      continue;
    }
    requests_.erase(rit);
    auto wit = workers_.find(req.worker);
    if (wit != workers_.end()) {
      wit->second.in_flight = std::max(0, wit->second.in_flight - 1);
      wit->second.evaluated += req.index.size();
    }
    if (jit == jobs_.end()) continue;
    Job& j = *jit->second;
    if (!req.index.empty()) {
      const double c = m.eval_seconds / static_cast<double>(req.index.size());
      j.cost_per_candidate_s = j.cost_per_candidate_s == 0 ? c : 0.8 * j.cost_per_candidate_s + 0.2 * c;
    }
    if (!j.batch_open || req.generation != static_cast<uint32_t>(j.opt->generation())) continue;
    for (size_t k = 0; k < req.index.size(); ++k) {
      const uint32_t i = req.index[k];
      TUNER_CHECK(i < j.slots.size(), "a request names only candidates of its generation");
      Slot& s = j.slots[i];
      if (s.state != Slot::State::kAssigned || s.request != req.id) continue;
      const transport::CandidateScoreMsg& e = m.scores[k];
      j.evals[i] = optim::Evaluation{e.f, e.violation, static_cast<optim::EvalStatus>(e.status)};
      s.state = Slot::State::kDone;
      ++j.done;
    }
  }
}

// ---- generations ---------------------------------------------------------------------------

void Coordinator::StartGeneration(Job& j) {
  j.batch = j.opt->Ask();
  j.slots.assign(j.batch.size(), Slot{});
  j.evals.assign(j.batch.size(), optim::Evaluation{});
  j.done = 0;
  j.batch_open = true;
}

void Coordinator::Checkpoint(Job& j) {
  const int generation = j.opt->generation();
  std::string state = jobspec::EncodeState(j.opt->Save());
  std::string record = ToRecord(j.history.back()).SerializeAsString();
  const double elapsed = Elapsed(j);
  writes_.Post([id = j.id, generation, state = std::move(state), record = std::move(record), elapsed](store::JobStore& s) {
    s.Checkpoint(id, generation, state, record, elapsed);
  });
}

void Coordinator::PublishProgress(Job& j) {
  const transport::GenerationRecordMsg& rec = j.history.back();
  const optim::Member* best = j.opt->Best();
  transport::ProgressMsg p;
  p.job_id = j.id;
  p.generation = rec.generation;
  p.generations = static_cast<uint32_t>(j.job->optimizer.generations);
  p.best_f = rec.best_f;
  p.best_feasible = j.best_feasible;
  p.mean_f = rec.mean_f;
  p.std_f = rec.std_f;
  p.infeasible = rec.infeasible;
  if (best) p.best_x = best->x;
  p.box_lower = j.opt->box().lower;
  p.box_upper = j.opt->box().upper;
  p.evaluations = rec.evaluations;
  p.elapsed_s = rec.elapsed_s;
  p.evals_per_s = rec.elapsed_s > 0 ? static_cast<double>(rec.evaluations) / rec.elapsed_s : 0;
  j.last_progress = Clock::now();
  j.progress_sent = rec.generation;
  Send("progress", [&] { progress_.Write(p); });
}

void Coordinator::CompleteGeneration(Job& j) {
  TUNER_CHECK(j.done == static_cast<int>(j.slots.size()) && j.evals.size() == j.batch.size(),
              "a generation is told to the optimiser only when every candidate is scored");
  const optim::GenerationStats s = j.opt->Tell(j.evals);
  j.batch_open = false;
  const double elapsed = Elapsed(j);
  transport::GenerationRecordMsg rec{static_cast<uint32_t>(s.generation), s.best_f, s.mean_f, s.std_f,
                                     s.evaluations, elapsed, static_cast<uint32_t>(s.infeasible)};
  j.history.push_back(rec);
  j.best_feasible = s.best_feasible;
  // A watcher needs a few samples a second, not one per generation of a fast job: progress goes
  // out for the first generation and then at most every `progress_interval` (the last one when the
  // job ends, in Finish), which takes a DDS write off most generations' critical path.
  if (j.progress_sent == 0 || Clock::now() - j.last_progress >= options_.progress_interval) PublishProgress(j);
  Checkpoint(j);
  // The durable status goes out at most every 200 ms meanwhile.
  if (Clock::now() - j.last_status >= std::chrono::milliseconds(200)) PublishStatus(j);
}

void Coordinator::Fail(Job& j, const std::string& why) {
  spdlog::error("job {} failed: {}", j.id, why);
  j.fail_reason = why;
  Finish(j, optim::StopReason::kNone);
}

// Ends a job: `reason` says why the optimiser stopped, or kNone with fail_reason set for a job
// that could not go on. The result of a failed job keeps the best of its completed generations
// (every one of them scored in full), under state "failed".
void Coordinator::Finish(Job& j, optim::StopReason reason) {
  j.batch_open = false;
  const bool failed = !j.fail_reason.empty();
  j.state = failed ? JobState::kFailed
                   : reason == optim::StopReason::kCancelled ? JobState::kCancelled : JobState::kDone;
  j.finished_unix_ms = NowUnixMs();
  j.message = failed ? j.fail_reason : optim::StopReasonName(reason);
  // Drop what is still out; late replies will not find their requests.
  for (auto it = requests_.begin(); it != requests_.end();) {
    if (it->second.job == j.id) {
      auto wit = workers_.find(it->second.worker);
      if (wit != workers_.end()) wit->second.in_flight = std::max(0, wit->second.in_flight - 1);
      it = requests_.erase(it);
    } else {
      ++it;
    }
  }
  if (!j.history.empty() && j.progress_sent != j.history.back().generation) PublishProgress(j);
  tuner::v1::JobRecord rec;
  rec.set_job_id(j.id);
  rec.set_name(j.job->name);
  rec.set_reason(j.message);
  rec.set_failed_requests(j.failed_requests);
  rec.set_lost_requests(j.lost_requests);
  for (const auto& [why, n] : j.failure_reasons) rec.add_failures(std::to_string(n) + " x " + why);
  rec.set_state(static_cast<int>(j.state));
  rec.set_tuning_preset(j.job->space.preset());
  for (const auto& n : j.job->space.FreeNames()) rec.add_free_names(n);
  rec.set_evaluations(j.opt->evaluations());
  rec.set_elapsed_s(Elapsed(j));
  for (const auto& r : j.history) *rec.mutable_history()->add_record() = ToRecord(r);
  if (const optim::Member* best = j.opt->Best()) {
    rec.set_has_best(true);
    rec.set_best_f(best->eval.f);
    for (double v : best->x) rec.add_best_x(v);
    const quadsim::Params full = j.job->space.Expand(best->x);
    for (double v : full) rec.add_best_params(v);
    std::string text;
    rec.set_metrics_json(DetailedMetricsJson(*j.job, full, &text));
    rec.set_metrics_text(text);
  }
  // The result and the final status go out once the store holds them (PublishStored): a result is
  // never published that a restart could not give again.
  j.stored = std::make_shared<std::atomic<bool>>(false);
  writes_.Post([id = j.id, state = static_cast<int>(j.state), msg = j.message, bytes = rec.SerializeAsString(),
                elapsed = Elapsed(j), stored = j.stored](store::JobStore& s) {
    s.Finish(id, state, msg, bytes, elapsed);
    stored->store(true);
  });
  j.unpublished = FromRecord(rec);
  unpublished_.push_back(j.id);
  // A finished job keeps its summary; its generation buffers go, and it leaves the dispatch rotation.
  j.batch.clear();
  j.slots.clear();
  j.evals.clear();
  job_order_.erase(std::remove(job_order_.begin(), job_order_.end(), j.id), job_order_.end());
  if (rr_next_ >= job_order_.size()) rr_next_ = 0;
  spdlog::info("job {} {}: {} after {} generations, {} evaluations in {:.3f} s, {:.3f} ms per evaluation on the "
               "workers, best f {}",
               j.id, transport::JobStateName(j.state), j.message, j.opt->generation(), j.opt->evaluations(),
               Elapsed(j), 1e3 * j.cost_per_candidate_s, rec.has_best() ? rec.best_f() : NAN);
}

void Coordinator::AdvanceJobs() {
  const std::vector<std::string> order = job_order_;  // Finish() removes jobs from the rotation
  for (const std::string& id : order) {
    Job& j = *jobs_[id];
    if (transport::IsTerminal(j.state)) continue;
    if (!j.fail_reason.empty()) {
      Fail(j, j.fail_reason);
      continue;
    }
    if (store_failing_) {
      // Paused: the open generation is completed (its checkpoint waits in the store's queue), no
      // new one is started and no job is finished until the store can be written.
      if (j.batch_open && j.done == static_cast<int>(j.slots.size())) CompleteGeneration(j);
      continue;
    }
    if (j.batch_open && j.done == static_cast<int>(j.slots.size())) CompleteGeneration(j);
    if (!j.batch_open) {
      optim::Termination term = j.job->termination;
      std::atomic<bool> cancelled{j.cancel};
      term.cancel = &cancelled;
      const optim::StopReason reason = optim::CheckTermination(*j.opt, term, Elapsed(j));
      if (reason != optim::StopReason::kNone) {
        Finish(j, reason);
        continue;
      }
      StartGeneration(j);
    } else if (j.cancel) {
      Finish(j, optim::StopReason::kCancelled);
      continue;
    }
    // Which workers could take this job's work: reachable, of this build, not unable to do it.
    int reachable = 0, other_build = 0, eligible = 0;
    for (const auto& [wid, w] : workers_) {
      if (!w.matched || w.leaving) continue;
      ++reachable;
      if (!w.compatible) {
        ++other_build;
      } else if (!j.unable.count(wid)) {
        ++eligible;
      }
    }
    if (eligible == 0 && !j.unable.empty() && reachable == other_build + static_cast<int>(j.unable.size())) {
      // Every worker of this build has tried and said it cannot evaluate this job.
      const auto& [wid, why] = *j.unable.begin();
      Fail(j, "no worker can evaluate this job (" + std::to_string(j.unable.size()) + " tried; " + wid + ": " + why + ")");
      continue;
    }
    const JobState want = eligible > 0 ? JobState::kRunning : JobState::kWaitingForWorkers;
    std::string waiting;
    if (want == JobState::kWaitingForWorkers) {
      waiting = other_build > 0 ? "no compatible worker: " + std::to_string(other_build) +
                                      " worker(s) score with another build (this coordinator's is " +
                                      tuning::BuildFingerprint() + ")"
                                : "no live worker; waiting for one to join";
    }
    if (j.state != want || (want == JobState::kWaitingForWorkers && j.message != waiting)) {
      j.state = want;
      if (want == JobState::kRunning && !j.started_running) {
        j.started_running = true;
        j.started = Clock::now();
      }
      if (want == JobState::kRunning && j.message.rfind("resumed", 0) != 0) j.message.clear();
      if (want == JobState::kWaitingForWorkers) j.message = waiting;
      writes_.Post([id = j.id, state = static_cast<int>(j.state), msg = j.message](store::JobStore& s) {
        s.SetState(id, state, msg);
      });
      PublishStatus(j);
    }
  }
}

// Round-robin over the jobs with pending candidates, one request at a time, into whichever
// eligible worker has the most free capacity: every running job gets a share of every worker.
void Coordinator::Dispatch() {
  for (;;) {
    if (job_order_.empty()) return;
    Job* job = nullptr;
    WorkerRec* target = nullptr;
    size_t n = 0;
    for (size_t k = 0; k < job_order_.size() && !job; ++k) {
      Job& j = *jobs_[job_order_[(rr_next_ + k) % job_order_.size()]];
      if (transport::IsTerminal(j.state) || !j.batch_open || !j.fail_reason.empty()) continue;
      size_t pending = 0;
      for (const Slot& s : j.slots) pending += s.state == Slot::State::kPending ? 1 : 0;
      if (pending == 0) continue;
      int free_threads = 0;
      for (const auto& [id, w] : workers_) {
        if (!Eligible(w, j)) continue;
        const int free = static_cast<int>(w.info.capacity) - w.in_flight;
        if (free > 0) free_threads += static_cast<int>(std::min<uint32_t>(w.info.threads, static_cast<uint32_t>(free)));
      }
      if (free_threads == 0) continue;
      // Request size: spread the generation over the free threads, but keep each request near
      // kRequestSeconds of work once the cost is known, so that fast workers take more of a
      // generation than slow ones; a multiple of eight, which fills the simulation's lockstep
      // chunks (eight lanes with AVX-512, four with AVX2), unless rounding up would leave free
      // threads without a request (256 candidates rounded to 32 requests of 8 kept half of 64
      // workers idle: 41 % efficiency instead of the 50 % a generation of two rounds allows).
      constexpr double kRequestSeconds = 0.05;
      const size_t spread = static_cast<size_t>(free_threads);
      size_t size = (pending + spread - 1) / spread;
      if (j.cost_per_candidate_s > 0) {
        size = std::min(size, static_cast<size_t>(std::max(1.0, kRequestSeconds / j.cost_per_candidate_s)));
      } else if (j.opt->generation() == 0) {
        size = std::min<size_t>(size, 4);  // measure the cost on small requests first
      }
      const size_t rounded = (size + 7) / 8 * 8;
      if ((pending + rounded - 1) / rounded >= spread) size = rounded;
      if (j.job->batch_size > 0) size = static_cast<size_t>(j.job->batch_size);
      size = std::min(size, pending);
      // Queueing a second request behind a running one only pays when requests are short (it
      // hides the round trip); long ones wait at the coordinator, so that whichever worker frees
      // a thread first takes the next one and no worker sits idle at the end of a generation.
      const bool long_requests = j.cost_per_candidate_s * static_cast<double>(size) >= 0.005;
      int best_free = 0;
      for (auto& [id, w] : workers_) {
        if (!Eligible(w, j)) continue;
        const int limit = long_requests ? static_cast<int>(std::min(w.info.threads, w.info.capacity))
                                        : static_cast<int>(w.info.capacity);
        const int free = limit - w.in_flight;
        if (free > best_free) {
          best_free = free;
          target = &w;
        }
      }
      if (!target) continue;
      job = &j;
      n = size;
      rr_next_ = (rr_next_ + k + 1) % job_order_.size();
    }
    if (!job) return;
    TUNER_CHECK(n > 0 && target != nullptr, "a request is sized and addressed before it is sent");
    Request req;
    req.id = next_request_++;
    req.job = job->id;
    req.worker = target->info.worker_id;
    req.generation = static_cast<uint32_t>(job->opt->generation());
    for (uint32_t i = 0; i < job->slots.size() && req.index.size() < n; ++i) {
      if (job->slots[i].state == Slot::State::kPending) req.index.push_back(i);
    }
    req.deadline = Clock::now() + options_.request_timeout;
    transport::EvalRequestMsg msg;
    msg.worker_id = req.worker;
    msg.request_id = req.id;
    msg.job_id = job->id;
    msg.generation = req.generation;
    msg.index = req.index;
    int attempt = 0;
    for (uint32_t i : req.index) {
      Slot& s = job->slots[i];
      s.state = Slot::State::kAssigned;
      s.request = req.id;
      attempt = std::max(attempt, s.attempts + s.losses);
      msg.x.insert(msg.x.end(), job->batch[i].begin(), job->batch[i].end());
    }
    msg.attempt = static_cast<uint32_t>(attempt);
    try {
      target->writer->WriteOnce(msg);
    } catch (const transport::Error& e) {
      spdlog::error("sending request {} to {}: {}", req.id, req.worker, e.what());
      for (uint32_t i : req.index) job->slots[i].state = Slot::State::kPending;
      return;
    }
    target->in_flight += 1;
    requests_[req.id] = std::move(req);
  }
}

}  // namespace service
