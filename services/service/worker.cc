#include "service/worker.h"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include "common/strings.h"
#include "jobspec/jobspec.h"
#include "tuning/fingerprint.h"

namespace service {

using transport::WorkerPartition;
namespace {

using common::HostName;

WorkerOptions Complete(WorkerOptions o) {
  if (o.threads < 1) o.threads = 1;
  if (o.capacity <= 0) o.capacity = 2 * o.threads;
  if (o.worker_id.empty()) o.worker_id = HostName() + "-" + std::to_string(getpid());
  common::RequirePlainName("worker id", o.worker_id);  // it names a DDS partition
  return o;
}

}  // namespace

Worker::Worker(const WorkerOptions& options)
    : options_(Complete(options)),
      domain_(options_.domain_id),
      // Presence, requests and results all live in the worker's own partition: under DDS
      // Security its permissions allow it to write there and nowhere else, which is what lets the
      // coordinator tell that a result comes from the worker its request went to.
      info_(domain_, WorkerPartition(options_.worker_id)),
      specs_(domain_),
      requests_(domain_, WorkerPartition(options_.worker_id)),
      results_(domain_, WorkerPartition(options_.worker_id)),
      waitset_(domain_),
      wake_(domain_),
      tasks_(options_.threads, [this](Task& t) { Evaluate(t.first, t.second); }) {
  waitset_.Attach(wake_.handle());
  waitset_.Attach(specs_.condition());
  waitset_.Attach(requests_.condition());
}

Worker::~Worker() { tasks_.Join(); }

void Worker::Run(const std::atomic<bool>& stop) {
  tuner::v1::WorkerInfo me;
  me.set_worker_id(options_.worker_id);
  me.set_host(HostName());
  me.set_pid(static_cast<int32_t>(getpid()));
  me.set_threads(static_cast<uint32_t>(options_.threads));
  me.set_capacity(static_cast<uint32_t>(options_.capacity));
  me.set_build(options_.pretend_build.empty() ? tuning::BuildFingerprint() : options_.pretend_build);
  me.set_wire_revision(transport::kWireRevision);
  info_.Write(me);
  spdlog::info("worker {} ready: {} threads, capacity {}", me.worker_id(), me.threads(), me.capacity());
  while (!stop.load()) {
    waitset_.Wait(std::chrono::milliseconds(50));
    HandleSpecs();
    HandleRequests();
  }
  // Shutdown: announce it (capacity 0: send nothing more), hand back what has not started, let
  // what is running finish, then dispose the presence so the coordinator sees a clean exit.
  me.set_capacity(0);
  info_.Write(me);
  tasks_.Close();
  const std::deque<Task> unstarted = tasks_.TakeUnstarted();
  HandleRequests();  // anything that arrived meanwhile is handed back too
  for (const auto& [req, job] : unstarted) Reply(ReplyTo(req, tuner::v1::EvalResult::HANDED_BACK));
  for (auto& p : waiting_for_spec_) Reply(ReplyTo(p.req, tuner::v1::EvalResult::HANDED_BACK));
  tasks_.Join();
  spdlog::info("worker {} handed back {} requests and leaves", options_.worker_id,
               unstarted.size() + waiting_for_spec_.size());
  info_.Dispose(me);
}

void Worker::HandleSpecs() {
  for (const auto& r : specs_.Take()) {
    const std::string& id = r.data.job_id();
    if (r.state != transport::InstanceState::kAlive) {
      jobs_.erase(id);
      rejected_specs_.erase(id);
      continue;
    }
    if (!r.valid && !r.malformed) continue;  // a key-only notice of the instance's state
    try {
      if (r.malformed) throw std::invalid_argument("specification bytes do not parse");
      tuning::TuningJob job =
          jobspec::ToTuningJob(r.data.spec(), jobspec::JobLimits::ForWorker(options_.max_table_bytes));
      // The coordinator resolved the same bytes; if this build resolves them to another job (other
      // defaults, another objective), its scores would not be the ones the job is defined by.
      const std::string fp = tuning::JobFingerprint(job);
      if (fp != r.data.fingerprint()) {
        throw std::invalid_argument("this worker resolves the job to fingerprint " + fp + ", the coordinator to " +
                                    r.data.fingerprint() + ": another build");
      }
      jobs_[id] = std::make_shared<const JobEntry>(std::move(job));
      spdlog::info("learned job {} ({} scenarios)", id, jobs_[id]->job().scenarios.size());
    } catch (const std::exception& e) {
      rejected_specs_[id] = e.what();
      spdlog::error("job {}: unusable specification: {}", id, e.what());
    }
  }
}

void Worker::HandleRequests() {
  std::vector<Pending> incoming;
  for (auto& r : requests_.Take()) {
    if (r.valid) incoming.push_back({std::move(r.data), std::chrono::steady_clock::now()});
  }
  std::vector<Pending> still_waiting;
  auto route = [&](Pending&& p) {
    auto it = jobs_.find(p.req.job_id());
    if (it != jobs_.end()) {
      // Closed: the worker is shutting down and hands the request back unstarted.
      if (!tasks_.Post({p.req, it->second})) Reply(ReplyTo(p.req, tuner::v1::EvalResult::HANDED_BACK));
      return;
    }
    auto rej = rejected_specs_.find(p.req.job_id());
    const bool expired = std::chrono::steady_clock::now() - p.arrived > options_.spec_wait;
    if (rej != rejected_specs_.end() || expired) {
      tuner::v1::EvalResult m = ReplyTo(p.req, tuner::v1::EvalResult::FAILED);
      m.set_error(rej != rejected_specs_.end() ? rej->second : "job specification never arrived");
      Reply(std::move(m));
      return;
    }
    still_waiting.push_back(std::move(p));
  };
  std::vector<Pending> earlier;
  earlier.swap(waiting_for_spec_);
  for (auto& p : earlier) route(std::move(p));
  for (auto& p : incoming) route(std::move(p));
  waiting_for_spec_ = std::move(still_waiting);
}

void Worker::Evaluate(const tuner::v1::EvalRequest& req, std::shared_ptr<const JobEntry> job) {
  const auto t0 = std::chrono::steady_clock::now();
  tuner::v1::EvalResult m = ReplyTo(req, tuner::v1::EvalResult::OK);
  try {
    const size_t dim = static_cast<size_t>(job->Dim());
    const size_t n = static_cast<size_t>(req.index_size());
    if (static_cast<size_t>(req.x_size()) != n * dim) {
      throw std::invalid_argument("request carries " + std::to_string(req.x_size()) + " values for " +
                                  std::to_string(n) + " candidates of " + std::to_string(dim) + " free parameters");
    }
    std::vector<optim::Vector> xs(n);
    for (size_t i = 0; i < n; ++i) {
      xs[i].assign(req.x().begin() + static_cast<long>(i * dim), req.x().begin() + static_cast<long>((i + 1) * dim));
    }
    for (const optim::Evaluation& e : job->EvaluateBatch(xs)) transport::PutScore(e, m.add_scores());
  } catch (const std::exception& e) {
    m.clear_scores();
    m.set_status(tuner::v1::EvalResult::FAILED);
    m.set_error(e.what());
  }
  m.set_eval_seconds(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  Reply(std::move(m));
}

tuner::v1::EvalResult Worker::ReplyTo(const tuner::v1::EvalRequest& req, tuner::v1::EvalResult::Status status) const {
  tuner::v1::EvalResult m;
  m.set_worker_id(options_.worker_id);
  m.set_request_id(req.request_id());
  m.set_job_id(req.job_id());
  m.set_generation(req.generation());
  *m.mutable_index() = req.index();
  m.set_status(status);
  return m;
}

void Worker::Reply(tuner::v1::EvalResult&& m) {
  try {
    std::lock_guard<std::mutex> lock(write_mu_);
    // A result written before the coordinator's reader has matched this writer is lost (results
    // are not replayed); with DDS Security the match can follow the request writer's by a key
    // exchange. So replies wait for a reader, but for at most kMatchGrace after it was first
    // missed: with the coordinator out of reach, nobody waits on every reply (its requests are
    // reassigned anyway).
    constexpr auto kMatchGrace = std::chrono::seconds(5);
    if (results_.MatchedReaders() > 0) {
      unmatched_since_.reset();
    } else {
      const auto now = std::chrono::steady_clock::now();
      if (!unmatched_since_) unmatched_since_ = now;
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(*unmatched_since_ + kMatchGrace - now);
      if (left.count() > 0 && results_.WaitForReaders(1, left)) {
        unmatched_since_.reset();
      } else {
        spdlog::warn("worker {}: no coordinator reads results; result {} is lost", options_.worker_id, m.request_id());
      }
    }
    results_.Write(m);
  } catch (const std::exception& e) {
    spdlog::error("worker {}: cannot send result {}: {}", options_.worker_id, m.request_id(), e.what());
  }
}

}  // namespace service
