#include "service/core.h"

#include <spdlog/spdlog.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <iterator>
#include <set>
#include <stdexcept>
#include <utility>

#include "checkpoint/checkpoint.h"
#include "common/check.h"
#include "common/job_state.h"
#include "tuning/fingerprint.h"

namespace service {

using common::IsTerminal;

std::string ConfirmBest(const tuning::TuningJob& job, tuner::v1::JobRecord& record) {
  if (record.state() != tuner::v1::Job::DONE || !record.has_best()) return "";
  const optim::Vector x(record.best_x().begin(), record.best_x().end());
  const optim::Evaluation replay = tuning::TuningProblem(job).Evaluate(x);
  const double claimed = record.best_f();
  if (std::memcmp(&replay.f, &claimed, sizeof claimed) == 0) return "";
  char why[200];
  std::snprintf(why, sizeof why, "the best's score f = %.17g is not confirmed: the coordinator's replay gives f = %.17g",
                claimed, replay.f);
  record.set_state(tuner::v1::Job::FAILED);
  record.set_reason(why);
  spdlog::error("job {}: {}", record.job_id(), why);
  return why;
}

CoordinatorCore::CoordinatorCore(const CoreOptions& options, uint64_t first_request_id)
    : options_(options), dispatch_(options.dispatch, first_request_id) {}

CoordinatorCore::Actions CoordinatorCore::TakeActions() {
  Actions a;
  std::swap(a, out_);
  return a;
}

// ---- jobs --------------------------------------------------------------------------------------

std::unique_ptr<CoordinatorCore::Job> CoordinatorCore::Build(const std::string& id, const std::string& client,
                                                             const tuner::v1::JobSpec& pb) const {
  auto j = std::make_unique<Job>();
  j->id = id;
  j->client = client;
  j->pb = pb;
  j->job = std::make_shared<const tuning::TuningJob>(jobspec::ToTuningJob(j->pb, options_.limits));
  j->fingerprint = tuning::JobFingerprint(*j->job);
  j->opt = std::make_unique<optim::Optimizer>(j->job->optimizer, j->job->space.FreeLower(), j->job->space.FreeUpper());
  j->job->termination.Validate();  // std::invalid_argument, before anything is published
  return j;
}

// The run loop is optim's (optim::Driver): its termination rules, cancellation included, decide
// before every generation whether the job goes on.
void CoordinatorCore::Admit(std::unique_ptr<Job> j, const Now& now) {
  // The shell stores a job before it submits it, and the store refuses a known id.
  TUNER_CHECK(!Contains(j->id), "a job is admitted once");
  optim::Termination term = j->job->termination;
  term.cancel = &j->cancel;
  j->driver = std::make_unique<optim::Driver>(*j->opt, term);
  out_.specs.push_back(j->id);
  dispatch_.AddJob(j->id, j->job->batch_size, j->client);
  Job& admitted = *j;
  jobs_[j->id] = std::move(j);
  QueueStatus(admitted, now);
}

std::string CoordinatorCore::Submit(const std::string& job_id, const std::string& client_id,
                                    const std::string& spec_text, const Now& now, std::string* name) {
  std::unique_ptr<Job> j;
  tuner::v1::JobSpec pb;
  try {
    pb = jobspec::ParseJobText(spec_text, "job " + job_id);
    j = Build(job_id, client_id, pb);
  } catch (const std::exception& e) {
    if (name) *name = pb.name();
    return e.what();
  }
  size_t held = 0;
  for (const auto& [id, other] : jobs_) {
    if (!IsTerminal(other->state)) held += HeldBytes(*other->job, other->spec_bytes);
  }
  j->spec_bytes = spec_text.size();
  const size_t needs = HeldBytes(*j->job, j->spec_bytes);
  if (held + needs > options_.max_held_bytes) {
    if (name) *name = pb.name();
    auto mb = [](size_t b) { return std::to_string((b + (1 << 20) - 1) >> 20) + " MB"; };
    return "the unfinished jobs hold about " + mb(held) + " and this one (population " +
           std::to_string(j->job->optimizer.population) + ") would hold " + mb(needs) +
           " more, beyond the coordinator's budget of " + mb(options_.max_held_bytes) +
           " (--max-job-memory-mb); submit it when others have finished";
  }
  j->submitted_unix_ms = now.unix_ms;
  spdlog::info("job {} ({}) accepted from {}: {} x {} {}", j->id, j->job->name, client_id,
               j->job->optimizer.population, j->job->optimizer.generations,
               j->job->optimizer.algorithm);
  Admit(std::move(j), now);
  return "";
}

std::string CoordinatorCore::Resume(const Stored& s) {
  std::unique_ptr<Job> j;
  try {
    j = Build(s.job_id, s.client_id, jobspec::ParseJobText(s.spec_text, s.job_id));
    if (!s.checkpoint.empty()) {
      optim::OptimizerState state = checkpoint::DecodeState(s.checkpoint);
      state.awaiting_results = false;  // checkpoints are taken between generations
      j->opt->Restore(state);
      j->start_state = std::make_shared<const optim::OptimizerState>(std::move(state));
    }
    for (const std::string& bytes : s.generations) {
      tuner::v1::GenerationRecord r;
      if (!r.ParseFromString(bytes)) throw std::runtime_error("a stored generation record does not parse");
      j->history.push_back(std::move(r));
    }
  } catch (const std::exception& e) {
    return e.what();
  }
  BestsFromHistory(*j);
  j->elapsed_before_s = s.elapsed_s;
  j->submitted_unix_ms = s.submitted_unix_ms;
  j->message = "resumed at generation " + std::to_string(j->opt->generation());
  spdlog::info("job {} resumed at generation {}", j->id, j->opt->generation());
  Admit(std::move(j), Now{});  // not running yet: its status needs no time
  return "";
}

bool CoordinatorCore::Cancel(const std::string& job_id) {
  auto it = jobs_.find(job_id);
  if (it == jobs_.end() || IsTerminal(it->second->state)) return false;
  spdlog::info("job {} cancelled", job_id);
  it->second->cancel = true;
  return true;
}

std::vector<std::string> CoordinatorCore::Unfinished() const {
  std::vector<std::string> out;
  for (const auto& [id, j] : jobs_) {
    if (!IsTerminal(j->state)) out.push_back(id);
  }
  return out;
}

const std::string* CoordinatorCore::OwnerOf(const std::string& job_id) const {
  const auto it = jobs_.find(job_id);
  return it == jobs_.end() ? nullptr : &it->second->client;
}

int CoordinatorCore::ActiveOf(const std::string& client_id) const {
  int n = 0;
  for (const auto& [id, j] : jobs_) n += !IsTerminal(j->state) && j->client == client_id ? 1 : 0;
  return n;
}

size_t CoordinatorCore::HeldBytes(const tuning::TuningJob& job, size_t spec_bytes) {
  const size_t dim = static_cast<size_t>(job.space.NumFree());
  return spec_bytes + static_cast<size_t>(job.optimizer.population) * (8 * dim * sizeof(double) + 256);
}

int CoordinatorCore::Active() const {
  int n = 0;
  for (const auto& [id, j] : jobs_) n += IsTerminal(j->state) ? 0 : 1;
  return n;
}

void CoordinatorCore::Published(const std::string& job_id) { Get(job_id).unpublished = false; }

void CoordinatorCore::Remove(const std::string& job_id) {
  auto it = jobs_.find(job_id);
  if (it == jobs_.end()) return;
  if (!IsTerminal(it->second->state)) dispatch_.RemoveJob(job_id);
  jobs_.erase(it);
}

CoordinatorCore::Job& CoordinatorCore::Get(const std::string& id) {
  return const_cast<Job&>(std::as_const(*this).Get(id));
}

const CoordinatorCore::Job& CoordinatorCore::Get(const std::string& id) const {
  auto it = jobs_.find(id);
  TUNER_CHECK(it != jobs_.end(), "the core knows every job it is asked about");
  return *it->second;
}

double CoordinatorCore::Elapsed(const Job& j, std::chrono::steady_clock::time_point now) const {
  if (!j.started_running) return j.elapsed_before_s;
  return j.elapsed_before_s + std::chrono::duration<double>(now - j.started).count();
}

const tuner::v1::JobSpec& CoordinatorCore::SpecOf(const std::string& job_id) const { return Get(job_id).pb; }
const std::string& CoordinatorCore::FingerprintOf(const std::string& job_id) const { return Get(job_id).fingerprint; }

const std::vector<optim::Vector>& CoordinatorCore::Batch(const std::string& job_id) const {
  return Get(job_id).driver->batch();
}

std::vector<const optim::Vector*> CoordinatorCore::Payload(const Dispatcher::Request& request) const {
  std::vector<const optim::Vector*> out;
  if (request.audit) {
    for (const optim::Vector& x : request.x) out.push_back(&x);
    return out;
  }
  const std::vector<optim::Vector>& batch = Batch(request.job);
  for (uint32_t i : request.index) out.push_back(&batch[i]);
  return out;
}

tuner::v1::JobStatus CoordinatorCore::Status(const std::string& job_id, const Now& now) const {
  const Job& j = Get(job_id);
  tuner::v1::JobStatus m;
  m.set_job_id(j.id);
  m.set_owner(j.client);
  m.set_name(j.job->name);
  m.set_state(j.state);
  m.set_message(j.message);
  m.set_generation(static_cast<uint32_t>(j.opt->generation()));
  m.set_generations(static_cast<uint32_t>(j.job->optimizer.generations));
  m.set_evaluations(j.opt->evaluations());
  if (const optim::Member* b = j.opt->Best()) m.set_best_f(b->eval.f);
  m.set_algorithm(j.job->optimizer.algorithm);
  m.set_elapsed_s(Elapsed(j, now.steady));
  m.set_submitted_unix_ms(j.submitted_unix_ms);
  m.set_finished_unix_ms(j.finished_unix_ms);
  m.set_evals_per_s(m.elapsed_s() > 0 ? static_cast<double>(m.evaluations()) / m.elapsed_s() : 0);
  if (j.unpublished) {
    // Over, but not final until its result is stored: a restart now would resume it.
    m.set_state(tuner::v1::Job::RUNNING);
    m.set_message("storing the result");
    m.set_finished_unix_ms(0);
  }
  if (store_failing_ && (!IsTerminal(j.state) || j.unpublished)) {
    m.set_state(tuner::v1::Job::PAUSED);
    m.set_message("paused: the job store cannot be written (" + store_error_ + "); resumes when it can");
  }
  return m;
}

void CoordinatorCore::QueueStatus(Job& j, const Now& now) {
  j.last_status = now.steady;
  out_.statuses.push_back(Status(j.id, now));
}

// ---- workers -----------------------------------------------------------------------------------

Dispatcher::Outcome CoordinatorCore::Answered(uint64_t request_id, const std::string& worker,
                                              const std::string& participant, bool handed_back,
                                              const std::string& failure, double eval_seconds,
                                              const std::vector<optim::Evaluation>& scores) {
  Dispatcher::Outcome o =
      dispatch_.Answered(request_id, worker, participant, handed_back, failure, eval_seconds, scores);
  for (const Dispatcher::Outcome::Mismatch& m : o.mismatches) disagreements_.push_back({m, o.request.job, worker});
  if (o.kind != Dispatcher::Outcome::Kind::kScored || o.accepted.empty() || o.request.audit) return o;
  auto it = jobs_.find(o.request.job);
  if (it != jobs_.end()) it->second->timeline.answered = true;
  return o;
}

void CoordinatorCore::StoreHealth(bool failing, const std::string& error, const Now& now) {
  store_error_ = error;
  if (failing == store_failing_) return;
  store_failing_ = failing;
  for (auto& [id, j] : jobs_) {
    if (!IsTerminal(j->state) || j->unpublished) QueueStatus(*j, now);
  }
}

// ---- generations -------------------------------------------------------------------------------

void CoordinatorCore::StartGeneration(Job& j) {
  j.timeline = {};
  dispatch_.OpenGeneration(j.id, static_cast<uint32_t>(j.opt->generation()), j.driver->batch().size());
}

void CoordinatorCore::QueueProgress(Job& j, const Now& now) {
  const tuner::v1::GenerationRecord& rec = j.history.back();
  const optim::Member* best = j.opt->Best();
  tuner::v1::Progress p;
  p.set_job_id(j.id);
  p.set_owner(j.client);
  p.set_generations(static_cast<uint32_t>(j.job->optimizer.generations));
  p.set_best_feasible(j.best_feasible);
  p.set_evals_per_s(rec.elapsed_s() > 0 ? static_cast<double>(rec.evaluations()) / rec.elapsed_s() : 0);
  tuner::v1::GenerationRecord* latest = p.mutable_latest();
  *latest = rec;
  if (best) latest->mutable_best_x()->Add(best->x.begin(), best->x.end());
  latest->mutable_box_lower()->Add(j.opt->box().lower.begin(), j.opt->box().lower.end());
  latest->mutable_box_upper()->Add(j.opt->box().upper.begin(), j.opt->box().upper.end());
  j.last_progress = now.steady;
  j.progress_sent = rec.generation();
  out_.progress.push_back(std::move(p));
}

void CoordinatorCore::CompleteGeneration(Job& j, const Now& now) {
  TUNER_CHECK(dispatch_.Complete(j.id), "a generation is told to the optimiser only when every candidate is scored");
  const double elapsed = Elapsed(j, now.steady);
  const int told = j.opt->generation();
  const std::vector<optim::Evaluation> scores = dispatch_.Scores(j.id);
  if (options_.audit) {
    for (const Dispatcher::Work::Candidate& c : dispatch_.WorkOf(j.id).candidates) {
      if (j.first_told.emplace(c.scorer, told).second) j.snapshots.emplace(told, j.start_state);
    }
  }
  const std::vector<optim::Vector> batch = options_.audit ? j.driver->batch() : std::vector<optim::Vector>{};
  const optim::GenerationStats s = j.driver->Tell(scores, elapsed).stats;
  if (options_.audit) {
    ChooseAudits(j, told, batch, scores);
    j.start_state = std::make_shared<const optim::OptimizerState>(j.opt->Save());
  }
  dispatch_.CloseGeneration(j.id);
  tuner::v1::GenerationRecord rec;
  rec.set_generation(static_cast<uint32_t>(s.generation));
  rec.set_best_f(s.best_f);
  rec.set_mean_f(s.mean_f);
  rec.set_std_f(s.std_f);
  rec.set_evaluations(s.evaluations);
  rec.set_elapsed_s(elapsed);
  rec.set_infeasible(static_cast<uint32_t>(s.infeasible));
  for (const optim::Evaluation& e : scores) {
    if (e.status == optim::EvalStatus::kFailed) continue;
    std::optional<double>& slot = e.Feasible() ? j.best_feasible_f : j.best_infeasible_f;
    if (!slot || e.f < *slot) slot = e.f;
  }
  if (j.best_feasible_f) rec.set_best_feasible_f(*j.best_feasible_f);
  if (j.best_infeasible_f) rec.set_best_infeasible_f(*j.best_infeasible_f);
  const Job::Timeline& t = j.timeline;
  if (t.first_sent && t.last_sent && t.first_answer && t.last_answer) {
    auto seconds = [&](auto to) { return std::chrono::duration<double>(*to - *t.first_sent).count(); };
    rec.set_sending_s(seconds(t.last_sent));
    rec.set_first_answer_s(seconds(t.first_answer));
    rec.set_last_answer_s(seconds(t.last_answer));
  }
  j.history.push_back(std::move(rec));
  j.best_feasible = s.best_feasible;
  // A watcher needs a few samples a second, not one per generation of a fast job: progress goes
  // out for the first generation and then at most every `progress_interval` (the last one when the
  // job ends, in Finish), which takes a DDS write off most generations' critical path.
  if (j.progress_sent == 0 || now.steady - j.last_progress >= options_.progress_interval) QueueProgress(j, now);
  j.unsaved.push_back(j.history.back().SerializeAsString());
  if (!j.checkpointed || now.steady - j.last_checkpoint >= options_.checkpoint_interval) {
    Checkpoint(j, elapsed, now);
  }
  if (now.steady - j.last_status >= options_.status_interval) QueueStatus(j, now);
}

namespace {
// A uniform draw in [0, 1) from a job's seed and a candidate's place (splitmix64): the audited
// fraction is the same for every run of a job, whoever scores it.
double AuditDraw(std::uint64_t seed, int generation, size_t index) {
  std::uint64_t z = seed ^ (static_cast<std::uint64_t>(generation) << 32) ^ (0x9e3779b97f4a7c15ULL * (index + 1));
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  z ^= z >> 31;
  return static_cast<double>(z >> 11) * 0x1.0p-53;
}
}  // namespace

// The lowest feasible and infeasible f so far, as the last kept record has them (none: unknown).
void CoordinatorCore::BestsFromHistory(Job& j) {
  j.best_feasible_f.reset();
  j.best_infeasible_f.reset();
  if (j.history.empty()) return;
  const tuner::v1::GenerationRecord& last = j.history.back();
  if (last.has_best_feasible_f()) j.best_feasible_f = last.best_feasible_f();
  if (last.has_best_infeasible_f()) j.best_infeasible_f = last.best_infeasible_f();
}

void CoordinatorCore::ChooseAudits(Job& j, int generation, const std::vector<optim::Vector>& batch,
                                   const std::vector<optim::Evaluation>& scores) {
  if (scores.empty()) return;
  std::set<size_t> chosen;
  size_t best = 0;
  for (size_t k = 1; k < scores.size(); ++k) best = optim::Better(scores[k], scores[best]) ? k : best;
  chosen.insert(best);
  // The optimiser's leader, when this generation gave it (its ranking may differ from Better's,
  // as epsilon levels do): the final best is always an audited candidate.
  if (const optim::Member* leader = j.opt->Best()) {
    for (size_t k = 0; k < batch.size(); ++k) {
      if (batch[k] == leader->x) {
        chosen.insert(k);
        break;
      }
    }
  }
  for (size_t k = 0; k < scores.size(); ++k) {
    if (AuditDraw(j.job->optimizer.seed, generation, k) < options_.audit_fraction) chosen.insert(k);
  }
  const Dispatcher::Work& w = dispatch_.WorkOf(j.id);
  for (size_t k : chosen) {
    dispatch_.AddAudit(j.id, {.generation = static_cast<uint32_t>(generation), .index = static_cast<uint32_t>(k),
                              .x = batch[k], .score = scores[k], .scorer = w.candidates[k].scorer});
  }
}

void CoordinatorCore::Arbitrate(const Dispatcher::Outcome::Mismatch& m, const std::string& job_id,
                                const std::string& auditor, const Now& now) {
  auto it = jobs_.find(job_id);
  if (it == jobs_.end()) return;
  Job& j = *it->second;
  optim::Evaluation truth;
  if (options_.replay) {
    truth = options_.replay(*j.job, m.audit.x);
  } else {
    if (!j.referee) j.referee = std::make_unique<tuning::TuningProblem>(*j.job);
    truth = j.referee->Evaluate(m.audit.x);
  }
  const std::string what = "candidate " + std::to_string(m.audit.index) + " of generation " +
                           std::to_string(m.audit.generation + 1) + " of job " + j.id;
  auto claim = [&](const optim::Evaluation& e) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "f = %.17g where the coordinator's replay gives f = %.17g", e.f, truth.f);
    return std::string(buf);
  };
  spdlog::warn("audit of {}: {} scored f = {:.17g}, {} f = {:.17g}; the replay decides", what, m.audit.scorer,
               m.audit.score.f, auditor, m.second.f);
  if (!SameScore(m.audit.score, truth)) Quarantine(m.audit.scorer, "scored " + what + " " + claim(m.audit.score), now);
  if (!SameScore(m.second, truth)) Quarantine(auditor, "scored " + what + " " + claim(m.second), now);
}

void CoordinatorCore::Quarantine(const std::string& worker, const std::string& why, const Now& now) {
  if (!dispatch_.Quarantine(worker, why)) return;
  spdlog::error("worker {} quarantined for the coordinator's life: it {}", worker, why);
  out_.quarantined.push_back({worker, why});
  for (auto& [id, j] : jobs_) {
    if (IsTerminal(j->state)) continue;
    const auto first = j->first_told.find(worker);
    if (first != j->first_told.end()) Rewind(*j, first->second, "worker " + worker + " was quarantined", now);
  }
}

// Back to the start of `generation`, the first one told a score of a worker now proven wrong:
// the optimiser's state then, the records before it, and a checkpoint there, so that a restart
// does not resume from a generation the wrong scores shaped.
void CoordinatorCore::Rewind(Job& j, int generation, const std::string& why, const Now& now) {
  const auto snap = j.snapshots.at(generation);
  dispatch_.Rewind(j.id, static_cast<uint32_t>(generation));
  j.opt = std::make_unique<optim::Optimizer>(j.job->optimizer, j.job->space.FreeLower(), j.job->space.FreeUpper());
  if (snap) j.opt->Restore(*snap);
  optim::Termination term = j.job->termination;
  term.cancel = &j.cancel;
  j.driver = std::make_unique<optim::Driver>(*j.opt, term);
  // The records not yet stored of the generations before `generation` go with the rewind's
  // checkpoint (they are the honest ones); those from `generation` on are dropped.
  const size_t told = j.history.size(), unsaved = j.unsaved.size();
  const size_t keep = static_cast<size_t>(std::max<long>(0, static_cast<long>(generation) - static_cast<long>(told - unsaved)));
  j.unsaved.resize(std::min(keep, unsaved));
  j.history.resize(static_cast<size_t>(generation));
  BestsFromHistory(j);
  std::erase_if(j.first_told, [&](const auto& e) { return e.second >= generation; });
  std::erase_if(j.snapshots, [&](const auto& e) { return e.first > generation; });
  j.start_state = snap;
  j.stop = optim::StopReason::kNone;
  const optim::Member* best = j.opt->Best();
  j.best_feasible = best != nullptr && best->eval.Feasible();
  j.progress_sent = std::min(j.progress_sent, static_cast<uint32_t>(generation));
  ++j.rewinds;
  j.message = "rewound to generation " + std::to_string(generation + 1) + ": " + why;
  spdlog::warn("job {} {}", j.id, j.message);
  out_.store.push_back(SaveCheckpoint{j.id, generation, snap ? checkpoint::EncodeState(*snap) : std::string(),
                                      std::move(j.unsaved), Elapsed(j, now.steady)});
  j.unsaved.clear();
  j.last_checkpoint = now.steady;
  j.checkpointed = true;
  QueueStatus(j, now);
}

void CoordinatorCore::Checkpoint(Job& j, double elapsed_s, const Now& now) {
  out_.store.push_back(SaveCheckpoint{j.id, j.opt->generation(), checkpoint::EncodeState(j.opt->Save()),
                                      std::move(j.unsaved), elapsed_s});
  j.unsaved.clear();
  j.last_checkpoint = now.steady;
  j.checkpointed = true;
}

void CoordinatorCore::Fail(Job& j, const std::string& why, const Now& now) {
  spdlog::error("job {} failed: {}", j.id, why);
  j.fail_reason = why;
  Finish(j, optim::StopReason::kNone, now);
}

// Ends a job: `reason` says why the optimiser stopped, or kNone with fail_reason set for a job
// that could not go on. The result of a failed job keeps the best of its completed generations
// (every one of them scored in full), under state "failed".
void CoordinatorCore::Finish(Job& j, optim::StopReason reason, const Now& now) {
  // Between generations (the driver said stop) the optimiser's state is that of the last told
  // generation; with a generation out (a cancel, a failure) it has asked for the next one.
  const bool between_generations = !dispatch_.WorkOf(j.id).open;
  const bool failed = !j.fail_reason.empty();
  j.state = failed ? tuner::v1::Job::FAILED
                   : reason == optim::StopReason::kCancelled ? tuner::v1::Job::CANCELLED : tuner::v1::Job::DONE;
  j.finished_unix_ms = now.unix_ms;
  j.message = failed ? j.fail_reason : optim::StopReasonName(reason);
  const Dispatcher::Work work = dispatch_.WorkOf(j.id);
  // Drop what is still out (late replies will not find their requests), and leave the rotation.
  dispatch_.RemoveJob(j.id);
  if (!j.history.empty() && j.progress_sent != j.history.back().generation()) QueueProgress(j, now);
  const double elapsed = Elapsed(j, now.steady);
  // The generations since the last checkpoint go to the store before the result does, but only
  // with a state between generations: a checkpoint is always one that a resume can go on from.
  // (With a generation out, the result alone holds their records.)
  if (!j.unsaved.empty() && between_generations) Checkpoint(j, elapsed, now);
  tuner::v1::JobRecord rec;
  rec.set_job_id(j.id);
  rec.set_owner(j.client);
  rec.set_name(j.job->name);
  rec.set_reason(j.message);
  rec.set_failed_requests(work.failed_requests);
  rec.set_audited(work.audited);
  rec.set_audits_waived(work.waived);
  rec.set_rewinds(static_cast<uint32_t>(j.rewinds));
  rec.set_speculated(work.speculated);
  rec.set_lost_requests(work.lost_requests);
  for (const auto& [why, n] : work.failure_reasons) rec.add_failures(std::to_string(n) + " x " + why);
  rec.set_state(j.state);
  rec.set_tuning_preset(j.job->space.preset());
  for (const auto& n : j.job->space.FreeNames()) rec.add_free_names(n);
  rec.set_evaluations(j.opt->evaluations());
  rec.set_elapsed_s(elapsed);
  for (const auto& r : j.history) *rec.mutable_history()->add_record() = r;
  if (const optim::Member* best = j.opt->Best()) {
    rec.set_has_best(true);
    rec.set_best_f(best->eval.f);
    for (double v : best->x) rec.add_best_x(v);
    const quadsim::Params full = j.job->space.Expand(best->x);
    for (double v : full) rec.add_best_params(v);
  }
  const double best_f = rec.has_best() ? rec.best_f() : NAN;
  j.unpublished = true;
  out_.store.push_back(SaveResult{std::move(rec), elapsed, j.job});
  // A finished job keeps its summary; its generation buffers go.
  spdlog::info("job {} {}: {} after {} generations, {} evaluations in {:.3f} s, {:.3f} ms per evaluation on the "
               "workers, best f {}",
               j.id, common::JobStateName(j.state), j.message, j.opt->generation(), j.opt->evaluations(),
               elapsed, 1e3 * work.cost_per_candidate_s, best_f);
}

void CoordinatorCore::Advance(Job& j, const Now& now) {
  if (j.fail_reason.empty()) j.fail_reason = dispatch_.WorkOf(j.id).fail_reason;
  if (!j.fail_reason.empty()) {
    Fail(j, j.fail_reason, now);
    return;
  }
  if (dispatch_.Complete(j.id)) CompleteGeneration(j, now);
  // Paused: the open generation was completed (its record waits for the next checkpoint), but no
  // new one is started and no job is finished until the store can be written.
  if (store_failing_) return;
  if (!dispatch_.WorkOf(j.id).open) {
    const optim::StopReason reason = j.stop != optim::StopReason::kNone ? j.stop : j.driver->Next(Elapsed(j, now.steady));
    if (reason != optim::StopReason::kNone) {
      // The result waits for its audits (the final best among them); a cancel does not.
      const size_t audits = dispatch_.WorkOf(j.id).audits.size();
      if (audits == 0 || j.cancel || reason == optim::StopReason::kCancelled) {
        Finish(j, j.cancel ? optim::StopReason::kCancelled : reason, now);
        return;
      }
      if (j.stop == optim::StopReason::kNone) {
        j.stop = reason;
        j.message = "confirming the result: " + std::to_string(audits) + " audits out";
        QueueStatus(j, now);
      }
    } else {
      StartGeneration(j);
    }
  } else if (j.cancel) {
    Finish(j, optim::StopReason::kCancelled, now);
    return;
  }
  // Which workers could take this job's work: reachable, of this build, not unable to do it.
  const Dispatcher::Reach reach = dispatch_.ReachOf(j.id);
  const auto& unable = dispatch_.WorkOf(j.id).unable;
  if (reach.eligible == 0 && !unable.empty() && reach.reachable == reach.other_build + static_cast<int>(unable.size())) {
    // Every worker of this build has tried and said it cannot evaluate this job.
    const auto& [wid, why] = *unable.begin();
    Fail(j, "no worker can evaluate this job (" + std::to_string(unable.size()) + " tried; " + wid + ": " + why + ")",
         now);
    return;
  }
  const State want = reach.eligible > 0 ? tuner::v1::Job::RUNNING : tuner::v1::Job::WAITING_FOR_WORKERS;
  std::string waiting;
  if (want == tuner::v1::Job::WAITING_FOR_WORKERS) {
    waiting = reach.other_build > 0 ? "no compatible worker: " + std::to_string(reach.other_build) +
                                          " worker(s) score with another build (this coordinator's is " +
                                          tuning::BuildFingerprint() + ")"
                                    : "no live worker; waiting for one to join";
  }
  if (j.state == want && (want != tuner::v1::Job::WAITING_FOR_WORKERS || j.message == waiting)) return;
  j.state = want;
  if (want == tuner::v1::Job::RUNNING && !j.started_running) {
    j.started_running = true;
    j.started = now.steady;
  }
  if (want == tuner::v1::Job::RUNNING && j.message.rfind("resumed", 0) != 0) j.message.clear();
  if (want == tuner::v1::Job::WAITING_FOR_WORKERS) j.message = waiting;
  out_.store.push_back(SaveState{j.id, j.state, j.message});
  QueueStatus(j, now);
}

void CoordinatorCore::Tick(const Now& now) {
  std::vector<Disagreement> disagreements;
  disagreements.swap(disagreements_);
  for (const Disagreement& d : disagreements) Arbitrate(d.mismatch, d.job, d.auditor, now);
  for (auto& [id, j] : jobs_) {
    Job::Timeline& t = j->timeline;
    if (!t.answered) continue;
    t.answered = false;
    if (!t.first_answer) t.first_answer = now.steady;
    t.last_answer = now.steady;
  }
  for (std::string& w : dispatch_.Expire(now.steady)) out_.hung.push_back(std::move(w));
  // Workers set aside for losing request after request: nothing they scored was wrong, so no job
  // goes back, but they are named as the quarantined are.
  for (auto& [w, why] : dispatch_.TakeSetAside()) out_.quarantined.push_back({w, why});
  const std::vector<std::string> order = dispatch_.jobs();  // Finish() removes jobs from the rotation
  for (const std::string& id : order) {
    Job& j = Get(id);
    if (!IsTerminal(j.state)) Advance(j, now);
  }
  std::vector<Dispatcher::Request> requests = dispatch_.Next(now.steady);
  for (const Dispatcher::Request& r : requests) {
    auto it = jobs_.find(r.job);
    if (it == jobs_.end() || r.generation != static_cast<uint32_t>(it->second->opt->generation())) continue;
    Job::Timeline& t = it->second->timeline;
    if (!t.first_sent) t.first_sent = now.steady;
    t.last_sent = now.steady;
  }
  out_.requests.insert(out_.requests.end(), std::make_move_iterator(requests.begin()),
                       std::make_move_iterator(requests.end()));
}

}  // namespace service
