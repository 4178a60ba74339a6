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

#include "checkpoint/checkpoint.h"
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

// Request ids are unique across restarts, so a reply to a request of an earlier coordinator is
// recognised as unknown and ignored.
uint64_t FirstRequestId() {
  return static_cast<uint64_t>(
             std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch())
                 .count())
         << 4;
}

DispatchLimits LimitsOf(const CoordinatorOptions& o) {
  DispatchLimits l;
  l.request_timeout = o.request_timeout;
  l.max_attempts = o.max_attempts;
  l.max_losses = o.max_losses;
  return l;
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
      wake_(domain_),
      dispatch_(LimitsOf(options), FirstRequestId()) {
  waitset_.Attach(wake_.handle());
  waitset_.Attach(submits_.condition());
  waitset_.Attach(controls_.condition());
  waitset_.Attach(result_requests_.condition());
  waitset_.Attach(results_.condition());
  waitset_.Attach(worker_info_.condition());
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
    const JobState st = s.state;
    if (!transport::IsTerminal(st)) {
      unfinished.push_back(std::move(s));
      return;
    }
    tuner::v1::JobStatus m;
    m.set_job_id(s.job_id);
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
        optim::OptimizerState state = checkpoint::DecodeState(s.checkpoint);
        state.awaiting_results = false;  // checkpoints are taken between generations
        j->opt->Restore(state);
      }
      StartDriver(*j);
      for (const std::string& bytes : s.generations) {
        tuner::v1::GenerationRecord r;
        if (!r.ParseFromString(bytes)) throw std::runtime_error("a stored generation record does not parse");
        j->history.push_back(std::move(r));
      }
    } catch (const std::exception& e) {
      spdlog::error("job {} cannot be resumed: {}", s.job_id, e.what());
      writes_.Post([id = s.job_id, why = std::string("cannot resume: ") + e.what()](store::JobStore& st) {
        st.Finish(id, tuner::v1::Job::FAILED, why, "", 0);
      });
      tuner::v1::JobStatus m;
      m.set_job_id(s.job_id);
      m.set_state(tuner::v1::Job::FAILED);
      m.set_message(std::string("cannot resume: ") + e.what());
      Send("status", [&] { status_.Write(m); });
      ListFinished(s.job_id);
      continue;
    }
    j->elapsed_before_s = s.elapsed_s;
    j->submitted_unix_ms = s.created_unix_ms;
    j->state = tuner::v1::Job::QUEUED;
    j->message = "resumed at generation " + std::to_string(j->opt->generation());
    spdlog::info("job {} resumed at generation {}", j->id, j->opt->generation());
    PublishSpec(*j);
    PublishStatus(*j);
    dispatch_.AddJob(j->id, j->job->batch_size);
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
  tuner::v1::JobStatus m;
  m.set_job_id(id);
  m.set_name(name);
  m.set_state(tuner::v1::Job::REJECTED);
  m.set_message(why);
  m.set_submitted_unix_ms(NowUnixMs());
  m.set_finished_unix_ms(m.submitted_unix_ms());
  Send("status", [&] { status_.Write(m); });
  ListFinished(id);
  writes_.Post([id, why](store::JobStore& s) { s.Finish(id, tuner::v1::Job::REJECTED, why, "", 0); });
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
    if (!store_.Insert(m.job_id, m.client_id, m.spec_text, tuner::v1::Job::QUEUED, "")) {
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
    StartDriver(*j);
  } catch (const std::exception& e) {
    Reject(m.job_id, j->pb.name(), e.what());
    return;
  }
  spdlog::info("job {} ({}) accepted from {}: {} x {} {}", j->id, j->job->name, m.client_id,
               j->job->optimizer.population, j->job->optimizer.generations,
               optim::AlgorithmName(j->job->optimizer.algorithm));
  PublishSpec(*j);
  PublishStatus(*j);
  dispatch_.AddJob(j->id, j->job->batch_size);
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
  tuner::v1::JobStatus m;
  m.set_job_id(j.id);
  m.set_name(j.job ? j.job->name : "");
  m.set_state(j.state);
  m.set_message(j.message);
  if (j.opt) {
    m.set_generation(static_cast<uint32_t>(j.opt->generation()));
    m.set_generations(static_cast<uint32_t>(j.job->optimizer.generations));
    m.set_evaluations(j.opt->evaluations());
    if (const optim::Member* b = j.opt->Best()) m.set_best_f(b->eval.f);
    m.set_algorithm(optim::AlgorithmName(j.job->optimizer.algorithm));
  }
  m.set_elapsed_s(Elapsed(j));
  m.set_submitted_unix_ms(j.submitted_unix_ms);
  m.set_finished_unix_ms(j.finished_unix_ms);
  m.set_evals_per_s(m.elapsed_s() > 0 ? static_cast<double>(m.evaluations()) / m.elapsed_s() : 0);
  if (store_failing_ && (!transport::IsTerminal(j.state) || j.unpublished)) {
    m.set_state(tuner::v1::Job::PAUSED);
    m.set_message("paused: the job store cannot be written (" +
                  (sync_store_error_.empty() ? writes_.LastError() : sync_store_error_) + "); resumes when it can");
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
    tuner::v1::Progress progress_key;
    progress_key.set_job_id(*it);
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
    tuner::v1::JobStatus key;
    key.set_job_id(old);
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
  if (Send("result", [&] { result_.Write(rec); })) served_[job_id] = now + options_.result_linger;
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
    tuner::v1::JobRecord key;
    key.set_job_id(it->first);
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
      const bool compatible = r.data.build == tuning::BuildFingerprint();
      const Dispatcher::Announcement a =
          dispatch_.Announced(id, r.writer.participant, r.data.threads, r.data.capacity, compatible);
      if (a.kind == Dispatcher::Announcement::Kind::kRestarted) {
        spdlog::warn("worker {} restarted (new participant {}); reassigning its {} requests", id,
                     r.writer.participant, a.lost);
      }
      if (a.kind == Dispatcher::Announcement::Kind::kNew) {
        if (!compatible) {
          spdlog::warn("worker {} scores with build {}, this coordinator with {}: it gets no work", id,
                       r.data.build.empty() ? "(none announced)" : r.data.build, tuning::BuildFingerprint());
        }
        // Directed delivery: a publisher in the worker's own partition reaches only it.
        WorkerLink link;
        link.writer = std::make_unique<transport::Writer<transport::EvalRequestMsg>>(domain_, WorkerPartition(id));
        spdlog::info("worker {} joined ({}, {} threads, capacity {})", id, r.data.host, r.data.threads,
                     r.data.capacity);
        links_[id] = std::move(link);
      }
      links_[id].info = r.data;
      if (a.now_leaving) spdlog::info("worker {} is shutting down", id);
      PublishWorkers(true);
      continue;
    }
    if (r.state == transport::InstanceState::kAlive) continue;
    // A worker that leaves cleanly announces it (capacity 0) and disposes its presence; one that
    // dies shows up as "no writers" when its lease expires.
    const bool leaving = dispatch_.workers().count(id) && dispatch_.workers().at(id).leaving;
    size_t lost = 0;
    if (!dispatch_.Left(id, r.writer.participant, r.state == transport::InstanceState::kDisposed, &lost)) {
      continue;  // unknown, or an earlier incarnation's end
    }
    const bool clean = leaving || r.state == transport::InstanceState::kDisposed;
    spdlog::warn("worker {} left ({}); reassigning its {} requests", id, clean ? "clean exit" : "lost, lease expired",
                 lost);
    tuner::v1::WorkerStatus gone;
    gone.set_worker_id(id);
    gone.set_host(links_[id].info.host);
    gone.set_alive(false);
    Send("worker status", [&] {
      worker_status_.Write(gone);
      worker_status_.Dispose(gone);
    });
    links_.erase(id);
  }
  for (const auto& [id, w] : dispatch_.workers()) {
    if (!w.matched && links_.at(id).writer->MatchedReaders() > 0) {
      dispatch_.Matched(id);
      PublishWorkers(true);
    }
  }
}

void Coordinator::PublishWorkers(bool force) {
  const auto now = Clock::now();
  if (!force && now - last_worker_publish_ < std::chrono::milliseconds(500)) return;
  last_worker_publish_ = now;
  for (const auto& [id, w] : dispatch_.workers()) {
    if (!w.matched) continue;  // listed once requests can reach it
    const transport::WorkerInfoMsg& info = links_.at(id).info;
    tuner::v1::WorkerStatus m;
    m.set_worker_id(id);
    m.set_host(info.host);
    m.set_threads(info.threads);
    m.set_capacity(info.capacity);
    m.set_in_flight(static_cast<uint32_t>(w.in_flight));
    m.set_alive(true);
    m.set_evaluated(w.evaluated);
    m.set_build(info.build);
    m.set_compatible(w.compatible);
    Send("worker status", [&] { worker_status_.Write(m); });
  }
}

void Coordinator::CheckDeadlines() {
  for (const std::string& w : dispatch_.Expire(Clock::now())) {
    spdlog::warn("worker {} did not answer a request in time: no more work for it until it answers", w);
  }
}

void Coordinator::HandleResults() {
  for (const auto& r : results_.Take()) {
    if (!r.valid) continue;
    const transport::EvalResultMsg& m = r.data;
    const Dispatcher::Request* sent = dispatch_.FindRequest(m.request_id);
    if (!sent || sent->worker != m.worker_id) continue;  // late, duplicate, from before a restart, misaddressed
    // The claim in the message is the sender's to choose; what counts is who wrote it: a writer in
    // the addressed worker's partition, of the participant that announced that worker.
    if (!FromWorkerPartition(r.writer, m.worker_id, "a result")) continue;
    const bool handed_back = m.status == transport::EvalStatusCode::kHandedBack;
    bool ok = m.status == transport::EvalStatusCode::kOk && m.index == sent->index && m.scores.size() == sent->index.size();
    for (size_t k = 0; ok && k < m.scores.size(); ++k) {
      ok = m.scores[k].status >= 0 && m.scores[k].status <= static_cast<int32_t>(optim::EvalStatus::kFailed);
    }
    std::string failure;
    if (!handed_back && !ok) {
      failure = m.status == transport::EvalStatusCode::kOk ? "malformed result" : m.error;
      if (failure.empty()) failure = "failed without a reason";
    }
    const Dispatcher::Outcome o =
        dispatch_.Answered(m.request_id, m.worker_id, r.writer.participant, handed_back, failure, m.eval_seconds);
    if (o.kind == Dispatcher::Outcome::Kind::kWrongParticipant) {
      if (refused_writers_.insert(r.writer.participant + " result").second) {
        spdlog::warn("ignoring results for worker {} from participant {}, which is not the one that announced it",
                     m.worker_id, r.writer.participant);
      }
      continue;
    }
    if (o.answered_again) spdlog::info("worker {} answers again", m.worker_id);
    if (o.kind == Dispatcher::Outcome::Kind::kFailed) {
      spdlog::warn("worker {} could not evaluate request {} of job {}: {}", m.worker_id, m.request_id, o.request.job,
                   failure);
      continue;
    }
    if (o.kind != Dispatcher::Outcome::Kind::kScored) continue;
    auto jit = jobs_.find(o.request.job);
    if (jit == jobs_.end()) continue;
    Job& j = *jit->second;
    for (size_t k : o.accepted) {
      const transport::CandidateScoreMsg& e = m.scores[k];
      j.evals[o.request.index[k]] = optim::Evaluation{e.f, e.violation, static_cast<optim::EvalStatus>(e.status)};
    }
  }
}

// ---- generations ---------------------------------------------------------------------------

// The run loop is optim's (optim::Driver): its termination rules, cancellation included, decide
// before every generation whether the job goes on.
void Coordinator::StartDriver(Job& j) {
  optim::Termination term = j.job->termination;
  term.cancel = &j.cancel;
  j.driver = std::make_unique<optim::Driver>(*j.opt, term);
}

void Coordinator::StartGeneration(Job& j) {
  j.evals.assign(j.driver->batch().size(), optim::Evaluation{});
  j.batch_open = true;
  dispatch_.OpenGeneration(j.id, static_cast<uint32_t>(j.opt->generation()), j.evals.size());
}

void Coordinator::Checkpoint(Job& j) {
  const int generation = j.opt->generation();
  std::string state = checkpoint::EncodeState(j.opt->Save());
  std::string record = j.history.back().SerializeAsString();
  const double elapsed = Elapsed(j);
  writes_.Post([id = j.id, generation, state = std::move(state), record = std::move(record), elapsed](store::JobStore& s) {
    s.Checkpoint(id, generation, state, record, elapsed);
  });
}

void Coordinator::PublishProgress(Job& j) {
  const tuner::v1::GenerationRecord& rec = j.history.back();
  const optim::Member* best = j.opt->Best();
  tuner::v1::Progress p;
  p.set_job_id(j.id);
  p.set_generations(static_cast<uint32_t>(j.job->optimizer.generations));
  p.set_best_feasible(j.best_feasible);
  p.set_evals_per_s(rec.elapsed_s() > 0 ? static_cast<double>(rec.evaluations()) / rec.elapsed_s() : 0);
  tuner::v1::GenerationRecord* latest = p.mutable_latest();
  *latest = rec;
  if (best) latest->mutable_best_x()->Add(best->x.begin(), best->x.end());
  latest->mutable_box_lower()->Add(j.opt->box().lower.begin(), j.opt->box().lower.end());
  latest->mutable_box_upper()->Add(j.opt->box().upper.begin(), j.opt->box().upper.end());
  j.last_progress = Clock::now();
  j.progress_sent = rec.generation();
  Send("progress", [&] { progress_.Write(p); });
}

void Coordinator::CompleteGeneration(Job& j) {
  TUNER_CHECK(dispatch_.Complete(j.id), "a generation is told to the optimiser only when every candidate is scored");
  const double elapsed = Elapsed(j);
  const optim::GenerationStats s = j.driver->Tell(j.evals, elapsed).stats;
  j.batch_open = false;
  dispatch_.CloseGeneration(j.id);
  tuner::v1::GenerationRecord rec;
  rec.set_generation(static_cast<uint32_t>(s.generation));
  rec.set_best_f(s.best_f);
  rec.set_mean_f(s.mean_f);
  rec.set_std_f(s.std_f);
  rec.set_evaluations(s.evaluations);
  rec.set_elapsed_s(elapsed);
  rec.set_infeasible(static_cast<uint32_t>(s.infeasible));
  j.history.push_back(std::move(rec));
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
  j.state = failed ? tuner::v1::Job::FAILED
                   : reason == optim::StopReason::kCancelled ? tuner::v1::Job::CANCELLED : tuner::v1::Job::DONE;
  j.finished_unix_ms = NowUnixMs();
  j.message = failed ? j.fail_reason : optim::StopReasonName(reason);
  const Dispatcher::Work work = dispatch_.WorkOf(j.id);
  // Drop what is still out (late replies will not find their requests), and leave the rotation.
  dispatch_.RemoveJob(j.id);
  if (!j.history.empty() && j.progress_sent != j.history.back().generation()) PublishProgress(j);
  tuner::v1::JobRecord rec;
  rec.set_job_id(j.id);
  rec.set_name(j.job->name);
  rec.set_reason(j.message);
  rec.set_failed_requests(work.failed_requests);
  rec.set_lost_requests(work.lost_requests);
  for (const auto& [why, n] : work.failure_reasons) rec.add_failures(std::to_string(n) + " x " + why);
  rec.set_state(j.state);
  rec.set_tuning_preset(j.job->space.preset());
  for (const auto& n : j.job->space.FreeNames()) rec.add_free_names(n);
  rec.set_evaluations(j.opt->evaluations());
  rec.set_elapsed_s(Elapsed(j));
  for (const auto& r : j.history) *rec.mutable_history()->add_record() = r;
  if (const optim::Member* best = j.opt->Best()) {
    rec.set_has_best(true);
    rec.set_best_f(best->eval.f);
    for (double v : best->x) rec.add_best_x(v);
    const quadsim::Params full = j.job->space.Expand(best->x);
    for (double v : full) rec.add_best_params(v);
    std::string text;
    *rec.mutable_metrics() = DetailedMetrics(*j.job, full, &text);
    rec.set_metrics_text(text);
  }
  // The result and the final status go out once the store holds them (PublishStored): a result is
  // never published that a restart could not give again.
  j.stored = std::make_shared<std::atomic<bool>>(false);
  writes_.Post([id = j.id, state = j.state, msg = j.message, bytes = rec.SerializeAsString(),
                elapsed = Elapsed(j), stored = j.stored](store::JobStore& s) {
    s.Finish(id, state, msg, bytes, elapsed);
    stored->store(true);
  });
  const double best_f = rec.has_best() ? rec.best_f() : NAN;
  j.unpublished = std::move(rec);
  unpublished_.push_back(j.id);
  // A finished job keeps its summary; its generation buffers go.
  j.evals.clear();
  spdlog::info("job {} {}: {} after {} generations, {} evaluations in {:.3f} s, {:.3f} ms per evaluation on the "
               "workers, best f {}",
               j.id, transport::JobStateName(j.state), j.message, j.opt->generation(), j.opt->evaluations(),
               Elapsed(j), 1e3 * work.cost_per_candidate_s, best_f);
}

void Coordinator::AdvanceJobs() {
  const std::vector<std::string> order = dispatch_.jobs();  // Finish() removes jobs from the rotation
  for (const std::string& id : order) {
    Job& j = *jobs_[id];
    if (transport::IsTerminal(j.state)) continue;
    if (j.fail_reason.empty()) j.fail_reason = dispatch_.WorkOf(id).fail_reason;
    if (!j.fail_reason.empty()) {
      Fail(j, j.fail_reason);
      continue;
    }
    if (store_failing_) {
      // Paused: the open generation is completed (its checkpoint waits in the store's queue), no
      // new one is started and no job is finished until the store can be written.
      if (j.batch_open && dispatch_.Complete(id)) CompleteGeneration(j);
      continue;
    }
    if (j.batch_open && dispatch_.Complete(id)) CompleteGeneration(j);
    if (!j.batch_open) {
      const optim::StopReason reason = j.driver->Next(Elapsed(j));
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
    const Dispatcher::Reach reach = dispatch_.ReachOf(id);
    const int reachable = reach.reachable, other_build = reach.other_build, eligible = reach.eligible;
    const auto& unable = dispatch_.WorkOf(id).unable;
    if (eligible == 0 && !unable.empty() && reachable == other_build + static_cast<int>(unable.size())) {
      // Every worker of this build has tried and said it cannot evaluate this job.
      const auto& [wid, why] = *unable.begin();
      Fail(j, "no worker can evaluate this job (" + std::to_string(unable.size()) + " tried; " + wid + ": " + why + ")");
      continue;
    }
    const JobState want = eligible > 0 ? tuner::v1::Job::RUNNING : tuner::v1::Job::WAITING_FOR_WORKERS;
    std::string waiting;
    if (want == tuner::v1::Job::WAITING_FOR_WORKERS) {
      waiting = other_build > 0 ? "no compatible worker: " + std::to_string(other_build) +
                                      " worker(s) score with another build (this coordinator's is " +
                                      tuning::BuildFingerprint() + ")"
                                : "no live worker; waiting for one to join";
    }
    if (j.state != want || (want == tuner::v1::Job::WAITING_FOR_WORKERS && j.message != waiting)) {
      j.state = want;
      if (want == tuner::v1::Job::RUNNING && !j.started_running) {
        j.started_running = true;
        j.started = Clock::now();
      }
      if (want == tuner::v1::Job::RUNNING && j.message.rfind("resumed", 0) != 0) j.message.clear();
      if (want == tuner::v1::Job::WAITING_FOR_WORKERS) j.message = waiting;
      writes_.Post([id = j.id, state = j.state, msg = j.message](store::JobStore& s) {
        s.SetState(id, state, msg);
      });
      PublishStatus(j);
    }
  }
}

// The dispatcher chooses the requests (dispatcher.h); here they become DDS writes.
void Coordinator::Dispatch() {
  const std::vector<Dispatcher::Request> out = dispatch_.Next(Clock::now());
  for (size_t k = 0; k < out.size(); ++k) {
    const Dispatcher::Request& req = out[k];
    const Job& job = *jobs_.at(req.job);
    transport::EvalRequestMsg msg;
    msg.worker_id = req.worker;
    msg.request_id = req.id;
    msg.job_id = req.job;
    msg.generation = req.generation;
    msg.index = req.index;
    msg.attempt = req.attempt;
    const std::vector<optim::Vector>& batch = job.driver->batch();
    for (uint32_t i : req.index) msg.x.insert(msg.x.end(), batch[i].begin(), batch[i].end());
    try {
      links_.at(req.worker).writer->WriteOnce(msg);
    } catch (const transport::Error& e) {
      spdlog::error("sending request {} to {}: {}", req.id, req.worker, e.what());
      // This one and the rest go back: they are chosen again on the next turn.
      for (size_t r = k; r < out.size(); ++r) dispatch_.Unsent(out[r]);
      return;
    }
  }
}

}  // namespace service
