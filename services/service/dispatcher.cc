#include "service/dispatcher.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "common/check.h"

namespace service {

// A request carries about this much work once the cost of a candidate is known (Next).
constexpr double kRequestSeconds = 0.05;
// Requests with less work than this are short: they may queue behind each other on a worker.
constexpr double kShortRequestSeconds = 0.005;
// The most candidates the simulation scores in lockstep (eight lanes with AVX-512).
constexpr size_t kLaneBatch = 8;

bool SameScore(const optim::Evaluation& a, const optim::Evaluation& b) {
  return std::memcmp(&a.f, &b.f, sizeof a.f) == 0 && std::memcmp(&a.violation, &b.violation, sizeof a.violation) == 0 &&
         a.status == b.status;
}

std::string ScoreProblem(const optim::Evaluation& e) {
  if (!std::isfinite(e.f)) return "f is " + std::to_string(e.f);
  if (!std::isfinite(e.violation) || e.violation < 0) return "violation is " + std::to_string(e.violation);
  if (e.status != optim::EvalStatus::kOk && e.status != optim::EvalStatus::kInfeasible &&
      e.status != optim::EvalStatus::kFailed) {
    return "status is " + std::to_string(static_cast<int>(e.status));
  }
  return "";
}

Dispatcher::Dispatcher(const DispatchLimits& limits, uint64_t first_request_id)
    : limits_(limits), next_request_(first_request_id) {}

// ---- jobs ------------------------------------------------------------------------------------

void Dispatcher::AddJob(const std::string& job, int batch_size, const std::string& client) {
  if (jobs_.count(job)) return;
  bool active = false;
  uint64_t least = UINT64_MAX;
  for (const auto& [id, w] : jobs_) {
    active = active || w.client == client;
    least = std::min(least, served_[w.client]);
  }
  if (!active) served_[client] = least == UINT64_MAX ? 0 : least;
  jobs_[job].batch_size = batch_size;
  jobs_[job].client = client;
  jobs_[job].ticket = ++tickets_;  // behind the jobs already there
  order_.push_back(job);
}

void Dispatcher::RemoveJob(const std::string& job) {
  for (const Request& r : RequestsWith(&Request::job, job)) Lose(r, false);
  jobs_.erase(job);
  order_.erase(std::remove(order_.begin(), order_.end(), job), order_.end());
}

void Dispatcher::OpenGeneration(const std::string& job, uint32_t generation, size_t candidates) {
  Work& w = jobs_.at(job);
  w.open = true;
  w.generation = generation;
  w.candidates.assign(candidates, Work::Candidate{});
  w.done = 0;
}

void Dispatcher::CloseGeneration(const std::string& job) {
  Work& w = jobs_.at(job);
  w.open = false;
  w.candidates.clear();
  w.done = 0;
}

bool Dispatcher::Complete(const std::string& job) const {
  const Work& w = jobs_.at(job);
  return w.open && w.done == w.candidates.size();
}

std::vector<optim::Evaluation> Dispatcher::Scores(const std::string& job) const {
  TUNER_CHECK(Complete(job), "a generation's scores are taken only when every candidate has one");
  std::vector<optim::Evaluation> out;
  out.reserve(jobs_.at(job).candidates.size());
  for (const Work::Candidate& c : jobs_.at(job).candidates) out.push_back(c.score);
  return out;
}

const Dispatcher::Work& Dispatcher::WorkOf(const std::string& job) const { return jobs_.at(job); }

void Dispatcher::AddAudit(const std::string& job, Work::Audit audit) {
  audit.assigned = false;
  jobs_.at(job).audits.push_back(std::move(audit));
}

void Dispatcher::Rewind(const std::string& job, uint32_t generation) {
  for (const Request& r : RequestsWith(&Request::job, job)) Lose(r, false);
  CloseGeneration(job);
  auto& audits = jobs_.at(job).audits;
  audits.erase(std::remove_if(audits.begin(), audits.end(),
                              [&](const Work::Audit& a) { return a.generation >= generation; }),
               audits.end());
}

// ---- workers ---------------------------------------------------------------------------------

std::vector<Dispatcher::Request> Dispatcher::RequestsWith(std::string Request::*field, const std::string& value) const {
  std::vector<Request> out;
  for (const auto& [id, r] : requests_) {
    if (r.*field == value) out.push_back(r);
  }
  return out;
}

void Dispatcher::Credit(Worker& w, uint32_t credit) const {
  w.threads = std::max<uint32_t>(1, std::min({w.announced_threads, credit, limits_.max_worker_threads}));
  // Room to queue behind each credited thread (pipelining), within what the worker said it takes.
  w.capacity = std::min(w.announced_capacity, 2 * w.threads);
}

Dispatcher::Announcement Dispatcher::Announced(const std::string& id, const std::string& participant,
                                               uint32_t threads, uint32_t capacity, bool compatible) {
  Announcement a;
  auto it = workers_.find(id);
  if (it == workers_.end()) {
    Worker w;
    w.participant = participant;
    w.announced_threads = threads;
    w.announced_capacity = capacity;
    w.compatible = compatible;
    const auto q = quarantined_.find(id);
    if (q != quarantined_.end()) w.quarantined = q->second;
    Credit(w, limits_.initial_worker_threads);
    workers_[id] = w;
    return a;
  }
  Worker& w = it->second;
  a.kind = Announcement::Kind::kKnown;
  if (w.participant != participant) {
    // Under DDS Security only a holder of the worker's certificate can announce its id, so this
    // is the worker restarted: what its previous incarnation had will not be answered.
    a.kind = Announcement::Kind::kRestarted;
    const std::vector<Request> lost = RequestsWith(&Request::worker, id);
    for (const Request& r : lost) Lose(r, true);
    a.lost = lost.size();
    w.participant = participant;
    w.hung = false;
    w.threads = limits_.initial_worker_threads;  // a new incarnation earns its credit again
  }
  w.announced_threads = threads;
  w.announced_capacity = capacity;
  Credit(w, w.threads);
  w.compatible = compatible;
  if (capacity == 0 && !w.leaving) {
    w.leaving = true;
    a.now_leaving = true;
  }
  return a;
}

void Dispatcher::Matched(const std::string& id) {
  auto it = workers_.find(id);
  if (it != workers_.end()) it->second.matched = true;
}

bool Dispatcher::Left(const std::string& id, const std::string& participant, bool clean, size_t* lost) {
  auto it = workers_.find(id);
  if (it == workers_.end() || it->second.participant != participant) return false;
  const bool counted = !(clean || it->second.leaving);
  const std::vector<Request> out = RequestsWith(&Request::worker, id);
  for (const Request& r : out) Lose(r, counted);
  if (lost) *lost = out.size();
  for (auto& [job, w] : jobs_) w.unable.erase(id);
  workers_.erase(it);
  return true;
}

bool Dispatcher::Quarantine(const std::string& id, const std::string& why) {
  // Once proven wrong is enough; a worker only set aside for its losses can still be proven wrong
  // (and then its scores must go, which the caller's rewind does).
  if (!proven_.insert(id).second) return false;
  quarantined_[id] = why;
  auto it = workers_.find(id);
  if (it != workers_.end()) it->second.quarantined = why;
  for (const Request& r : RequestsWith(&Request::worker, id)) Lose(r, false);
  for (auto& [job, w] : jobs_) {
    for (Work::Candidate& c : w.candidates) {
      if (c.state != Work::Slot::kDone || c.scorer != id) continue;
      c.state = Work::Slot::kPending;
      c.scorer.clear();
      --w.done;
    }
    w.audits.erase(std::remove_if(w.audits.begin(), w.audits.end(), [&](const Work::Audit& a) { return a.scorer == id; }),
                   w.audits.end());
  }
  return true;
}

// ---- results ---------------------------------------------------------------------------------

const Dispatcher::Request* Dispatcher::FindRequest(uint64_t id) const {
  const auto it = requests_.find(id);
  return it == requests_.end() ? nullptr : &it->second;
}

// A request that will not be answered: its candidates go back to pending, to be sent to another
// worker. Failures reported by workers and losses are counted per candidate, against separate
// limits; past either the job cannot go on, and its fail reason says why.
bool Dispatcher::WorkerLost(const std::string& worker) {
  Streak& st = streaks_[worker];
  // The requests a worker loses at once (a crash, a lease, a restart with several out) are one
  // loss of its: they all share the streak's count.
  if (st.losses > 0 && st.last == now_) return st.losses == 1;
  st.last = now_;
  ++st.losses;
  // Backoff: 250 ms, 500 ms, 1 s, ... at most 30 s, from the time last given.
  const auto wait = std::min<std::chrono::milliseconds>(std::chrono::seconds(30),
                                                        limits_.loss_backoff * (1 << std::min(st.losses - 1, 16)));
  st.until = now_ + wait;
  if (st.losses >= limits_.max_worker_losses && !quarantined_.count(worker)) {
    const std::string why = "lost " + std::to_string(st.losses) +
                            " requests in a row without answering one (it died, hung, reconnected or left each time)";
    quarantined_[worker] = why;
    auto it = workers_.find(worker);
    if (it != workers_.end()) it->second.quarantined = why;
    set_aside_.emplace_back(worker, why);
  }
  return st.losses == 1;
}

std::vector<std::pair<std::string, std::string>> Dispatcher::TakeSetAside() {
  std::vector<std::pair<std::string, std::string>> out;
  out.swap(set_aside_);
  return out;
}

void Dispatcher::Track(const Request& r, int sign) {
  const auto j = jobs_.find(r.job);
  if (j == jobs_.end() || sign < 0) return;  // what was sent stays served, answered or not
  served_[j->second.client] += r.index.size();
}

void Dispatcher::Lose(const Request& req, bool count, bool failure, const std::string& why) {
  if (requests_.count(req.id)) Track(req, -1);
  requests_.erase(req.id);
  auto wit = workers_.find(req.worker);
  if (wit != workers_.end()) wit->second.in_flight = std::max(0, wit->second.in_flight - 1);
  // A worker that keeps losing requests pays for it, not the candidates: only the first loss of
  // its streak counts against them (a candidate that brings down worker after worker still fails
  // its job), and it waits before it gets more.
  const bool charge = count && !failure ? WorkerLost(req.worker) : count;
  auto jit = jobs_.find(req.job);
  if (jit == jobs_.end()) return;
  Work& j = jit->second;
  if (count) ++(failure ? j.failed_requests : j.lost_requests);
  if (failure) ++j.failure_reasons[why];
  if (req.audit) {
    // An audit lost goes out again to another worker; it counts against no candidate.
    for (Work::Audit& a : j.audits) {
      if (a.assigned && a.request == req.id) a.assigned = false;
    }
    return;
  }
  if (!j.open || req.generation != j.generation) return;
  for (uint32_t i : req.index) {
    Work::Candidate& s = j.candidates[i];
    if (s.state != Work::Slot::kAssigned || (s.request != req.id && s.backup != req.id)) continue;
    if (s.backup != 0) {
      // The other copy is still out: the candidate waits for it.
      s.request = s.request == req.id ? s.backup : s.request;
      s.backup = 0;
      continue;
    }
    s.state = Work::Slot::kPending;
    if (!charge || !j.fail_reason.empty()) continue;
    const std::string where = "candidate " + std::to_string(i) + " of generation " + std::to_string(req.generation + 1);
    if (failure && ++s.attempts >= limits_.max_attempts) {
      j.fail_reason = where + " could not be evaluated on " + std::to_string(s.attempts) + " attempts; last: " + why;
    } else if (!failure && ++s.losses >= limits_.max_losses) {
      j.fail_reason = where + " was lost " + std::to_string(s.losses) +
                      " times with the workers evaluating it (they died, hung or left)";
    }
  }
}

Dispatcher::Outcome Dispatcher::Answered(uint64_t id, const std::string& worker, const std::string& participant,
                                         bool handed_back, const std::string& failure, double eval_seconds,
                                         const std::vector<optim::Evaluation>& scores) {
  Outcome out;
  auto rit = requests_.find(id);
  if (rit == requests_.end() || rit->second.worker != worker) {
    // A late answer (its request expired) from the worker's own participant: it is alive again.
    auto w = workers_.find(worker);
    if (w != workers_.end() && w->second.participant == participant && w->second.hung) {
      w->second.hung = false;
      out.answered_again = true;
    }
    return out;
  }
  auto owner = workers_.find(worker);
  if (owner == workers_.end() || owner->second.participant != participant) {
    out.kind = Outcome::Kind::kWrongParticipant;
    return out;
  }
  if (owner->second.hung) {
    owner->second.hung = false;
    out.answered_again = true;
  }
  out.request = rit->second;
  const Request& req = out.request;
  if (handed_back) {
    out.kind = Outcome::Kind::kHandedBack;
    Lose(req, false);
    return out;
  }
  auto jit = jobs_.find(req.job);
  if (!failure.empty()) {
    out.kind = Outcome::Kind::kFailed;
    // What a worker cannot do for a job (its spec is unusable there, a request it cannot read) it
    // will not do on a retry: the job's work goes to the others.
    if (jit != jobs_.end()) jit->second.unable[worker] = failure;
    Lose(req, true, true, failure);
    return out;
  }
  TUNER_CHECK(scores.size() == req.index.size(), "a scored answer carries one score per candidate");
  for (size_t k = 0; k < scores.size(); ++k) {
    const std::string problem = ScoreProblem(scores[k]);
    if (problem.empty()) continue;
    // A score no evaluation can give is a failure of the worker that sent it, never a result.
    const std::string why = "invalid score for candidate " + std::to_string(req.index[k]) + ": " + problem;
    out.kind = Outcome::Kind::kFailed;
    if (jit != jobs_.end()) jit->second.unable[worker] = why;
    Lose(req, true, true, why);
    return out;
  }
  out.kind = Outcome::Kind::kScored;
  Track(rit->second, -1);
  requests_.erase(rit);
  Worker& w = owner->second;
  // Every credited thread was busy and it answered: it has earned one more.
  if (w.in_flight >= static_cast<int>(w.threads)) Credit(w, w.threads + 1);
  w.in_flight = std::max(0, w.in_flight - 1);
  w.evaluated += req.index.size();
  streaks_.erase(worker);  // it answers: its streak of losses is over
  if (jit == jobs_.end()) return out;
  Work& j = jit->second;
  if (req.audit) {
    for (size_t k = 0; k < req.index.size(); ++k) {
      auto a = std::find_if(j.audits.begin(), j.audits.end(), [&](const Work::Audit& x) {
        return x.assigned && x.request == req.id && x.slot == k;
      });
      if (a == j.audits.end()) continue;
      if (SameScore(a->score, scores[k])) {
        ++j.audited;
      } else {
        out.mismatches.push_back({*a, scores[k]});
      }
      out.accepted.push_back(k);
      j.audits.erase(a);
    }
    return out;
  }
  if (!req.index.empty() && std::isfinite(eval_seconds) && eval_seconds >= 0) {
    // The worker's own report of its time: believed within bounds (a microsecond to an hour a
    // candidate), so that no answer can make a deadline or a request size meaningless.
    const double c = std::clamp(eval_seconds / static_cast<double>(req.index.size()), 1e-6, 3600.0);
    j.cost_per_candidate_s = j.cost_per_candidate_s == 0 ? c : 0.8 * j.cost_per_candidate_s + 0.2 * c;
  }
  if (!j.open || req.generation != j.generation) return out;
  for (size_t k = 0; k < req.index.size(); ++k) {
    const uint32_t i = req.index[k];
    TUNER_CHECK(i < j.candidates.size(), "a request names only candidates of its generation");
    Work::Candidate& s = j.candidates[i];
    if (s.state != Work::Slot::kAssigned || (s.request != req.id && s.backup != req.id)) continue;
    s.state = Work::Slot::kDone;
    s.backup = 0;
    s.score = scores[k];
    s.scorer = worker;
    ++j.done;
    out.accepted.push_back(k);
  }
  return out;
}

// ---- time ------------------------------------------------------------------------------------

std::vector<std::string> Dispatcher::Expire(Time now) {
  now_ = std::max(now_, now);
  std::vector<Request> late;
  for (const auto& [id, req] : requests_) {
    // A request sent before its job's cost was known had the long deadline; once the cost is
    // known, it is held to what its work should take (a black hole holds nothing for a minute).
    Time deadline = req.deadline;
    const auto jit = jobs_.find(req.job);
    if (jit != jobs_.end() && jit->second.cost_per_candidate_s > 0) {
      deadline = std::min(deadline, DeadlineOf(jit->second, req.index.size(), req.sent));
    }
    if (now > deadline) late.push_back(req);
  }
  std::vector<std::string> hung;
  for (const Request& req : late) {
    // A worker that accepts work and does not answer is taken out of the rotation until it says
    // something again; what it had goes to the others.
    auto wit = workers_.find(req.worker);
    if (wit != workers_.end() && !wit->second.hung) {
      wit->second.hung = true;
      Credit(wit->second, wit->second.threads / 2);
      hung.push_back(req.worker);
    }
    Lose(req, true);
  }
  return hung;
}

// ---- dispatch --------------------------------------------------------------------------------

bool Dispatcher::Eligible(const Worker& w, const std::string& worker_id, const Work& work) const {
  if (!w.matched || !w.compatible || w.hung || w.leaving || !w.quarantined.empty() || work.unable.count(worker_id)) {
    return false;
  }
  const auto st = streaks_.find(worker_id);
  return st == streaks_.end() || now_ >= st->second.until;
}

Dispatcher::Reach Dispatcher::ReachOf(const std::string& job) const {
  const Work& j = jobs_.at(job);
  Reach r;
  for (const auto& [id, w] : workers_) {
    if (!w.matched || w.leaving || !w.quarantined.empty()) continue;
    ++r.reachable;
    if (!w.compatible) {
      ++r.other_build;
    } else if (!j.unable.count(id)) {
      ++r.eligible;
    }
  }
  return r;
}

bool Dispatcher::NextAudit(const std::string& jid, Work& j, Time now, std::vector<Request>& out) {
  if (j.audits.empty()) return false;
  bool any = false;
  for (const auto& [id, w] : workers_) any = any || Eligible(w, id, j);
  if (!any) return false;  // the job waits for workers; so do its audits
  // An audit no other worker could ever take (the scorer is the only one left for the job) is
  // waived: the coordinator's replay of the final best is then the only check (docs/service.md).
  // A worker that is there but cannot take work just now (backing off after a loss, not yet
  // matched) still counts: the audit waits for it. A hung one does not (it may never answer).
  auto other = [&](const std::string& scorer) {
    for (const auto& [id, w] : workers_) {
      if (id != scorer && w.compatible && !w.leaving && !w.hung && w.quarantined.empty() && !j.unable.count(id)) {
        return true;
      }
    }
    return false;
  };
  for (auto it = j.audits.begin(); it != j.audits.end();) {
    if (!it->assigned && !other(it->scorer)) {
      ++j.waived;
      it = j.audits.erase(it);
    } else {
      ++it;
    }
  }
  // Audits go out eight at a time, which fills the simulation's lockstep lanes: one candidate
  // alone costs a worker about as long as four or eight together (the scalar path). So they wait
  // for each other, over generations, and go out short of eight only when the job has no
  // generation open (it is confirming its result); cheap candidates go in larger pieces.
  auto due_for = [&](const std::string& id) {
    size_t n = 0;
    for (const Work::Audit& a : j.audits) n += !a.assigned && a.scorer != id ? 1 : 0;
    return n;
  };
  Worker* target = nullptr;
  const std::string* target_id = nullptr;
  int best_free = 0;
  for (auto& [id, w] : workers_) {
    const int free = static_cast<int>(w.capacity) - w.in_flight;
    if (free <= best_free || !Eligible(w, id, j)) continue;
    const size_t due = due_for(id);
    if (due == 0 || (due < kLaneBatch && j.open)) continue;
    best_free = free;
    target = &w;
    target_id = &id;
  }
  if (!target) return false;
  const size_t limit =
      std::max(kLaneBatch, j.cost_per_candidate_s > 0
                               ? static_cast<size_t>(kShortRequestSeconds / j.cost_per_candidate_s)
                               : size_t{0});
  Request req;
  req.id = next_request_++;
  req.job = jid;
  req.worker = *target_id;
  req.audit = true;
  req.sent = now;
  // Candidates of several generations may share a request: each audit knows its place in it.
  for (Work::Audit& a : j.audits) {
    if (a.assigned || a.scorer == *target_id) continue;
    if (req.index.empty()) req.generation = a.generation;
    a.assigned = true;
    a.request = req.id;
    a.slot = static_cast<uint32_t>(req.index.size());
    req.index.push_back(a.index);
    req.x.push_back(a.x);
    if (req.index.size() >= limit) break;
  }
  req.deadline = DeadlineOf(j, req.index.size(), now);
  target->in_flight += 1;
  requests_[req.id] = req;
  Track(req, +1);
  out.push_back(std::move(req));
  return true;
}

Dispatcher::Time Dispatcher::DeadlineOf(const Work& j, size_t size, Time now) const {
  if (j.cost_per_candidate_s <= 0) return now + limits_.request_timeout;
  const auto expected =
      std::chrono::duration<double>(limits_.deadline_factor * j.cost_per_candidate_s * static_cast<double>(size));
  const auto d = std::chrono::duration_cast<std::chrono::milliseconds>(expected);
  return now + std::clamp(d, std::min(limits_.min_request_timeout, limits_.request_timeout), limits_.request_timeout);
}

bool Dispatcher::NextSpeculative(const std::string& jid, Work& j, Time now, std::vector<Request>& out) {
  if (!j.open || j.cost_per_candidate_s <= 0 || j.done == j.candidates.size()) return false;
  // An idle worker: nothing out at all.
  Worker* idle = nullptr;
  const std::string* idle_id = nullptr;
  for (auto& [id, w] : workers_) {
    if (w.in_flight == 0 && w.capacity > 0 && Eligible(w, id, j)) {
      idle = &w;
      idle_id = &id;
      break;
    }
  }
  if (!idle) return false;
  // The oldest of the job's requests out for longer than it should take, with candidates that
  // have no copy out yet.
  const Request* straggler = nullptr;
  for (const auto& [rid, r] : requests_) {
    if (r.job != jid || r.audit || r.speculative || r.worker == *idle_id || r.generation != j.generation) continue;
    const double expected = j.cost_per_candidate_s * static_cast<double>(r.index.size());
    if (std::chrono::duration<double>(now - r.sent).count() < limits_.speculate_factor * expected) continue;
    const bool uncovered = std::any_of(r.index.begin(), r.index.end(), [&](uint32_t i) {
      const Work::Candidate& c = j.candidates[i];
      return c.state == Work::Slot::kAssigned && c.request == r.id && c.backup == 0;
    });
    if (uncovered && (!straggler || r.sent < straggler->sent)) straggler = &r;
  }
  if (!straggler) return false;
  Request copy;
  copy.id = next_request_++;
  copy.job = jid;
  copy.worker = *idle_id;
  copy.generation = straggler->generation;
  copy.attempt = straggler->attempt;
  copy.speculative = true;
  for (uint32_t i : straggler->index) {
    Work::Candidate& c = j.candidates[i];
    if (c.state != Work::Slot::kAssigned || c.request != straggler->id || c.backup != 0) continue;
    c.backup = copy.id;
    copy.index.push_back(i);
  }
  copy.sent = now;
  copy.deadline = DeadlineOf(j, copy.index.size(), now);
  j.speculated += copy.index.size();
  idle->in_flight += 1;
  requests_[copy.id] = copy;
  Track(copy, +1);
  out.push_back(std::move(copy));
  return true;
}

std::vector<Dispatcher::Request> Dispatcher::Next(Time now) {
  now_ = std::max(now_, now);
  std::vector<Request> out;
  std::map<std::string, size_t> long_size;  // per job: its long requests' size in this call
  for (;;) {
    if (order_.empty()) return out;
    Work* job = nullptr;
    const std::string* job_id = nullptr;
    Worker* target = nullptr;
    const std::string* target_id = nullptr;
    size_t n = 0;
    bool audit_sent = false;
    uint64_t chosen_load = 0;
    for (size_t k = 0; k < order_.size(); ++k) {
      const std::string& jid = order_[k];
      Work& j = jobs_.at(jid);
      if (!j.fail_reason.empty()) continue;
      size_t pending = 0;
      for (const Work::Candidate& s : j.candidates) pending += s.state == Work::Slot::kPending ? 1 : 0;
      if (pending == 0) {
        // Audits fill what the job's generation leaves free (its tail), in the same rotation;
        // then an idle worker takes a copy of a straggler.
        if (NextAudit(jid, j, now, out) || NextSpeculative(jid, j, now, out)) {
          j.ticket = ++tickets_;
          audit_sent = true;
          break;
        }
        continue;
      }
      // Threads that could start a request now: with pipelining, those with room in their
      // worker's capacity; for long requests only idle ones (below).
      int free_threads = 0, idle_threads = 0;
      for (const auto& [id, w] : workers_) {
        if (!Eligible(w, id, j)) continue;
        const int free = static_cast<int>(w.capacity) - w.in_flight;
        if (free > 0) free_threads += static_cast<int>(std::min<uint32_t>(w.threads, static_cast<uint32_t>(free)));
        const int idle = static_cast<int>(std::min(w.threads, w.capacity)) - w.in_flight;
        if (idle > 0) idle_threads += idle;
      }
      if (free_threads == 0) continue;
      // Request size: spread the generation over the free threads, but keep each request near
      // kRequestSeconds of work once the cost is known, so that fast workers take more of a
      // generation than slow ones; a multiple of eight, which fills the simulation's lockstep
      // chunks (eight lanes with AVX-512, four with AVX2), unless rounding up would leave free
      // threads without a request (256 candidates rounded to 32 requests of 8 kept half of 64
      // workers idle: 41 % efficiency instead of the 50 % a generation of two rounds allows).
      auto sized = [&](int threads) {
        const size_t spread = static_cast<size_t>(threads);
        size_t size = (pending + spread - 1) / spread;
        if (j.cost_per_candidate_s > 0) {
          size = std::min(size, static_cast<size_t>(std::max(1.0, kRequestSeconds / j.cost_per_candidate_s)));
        } else if (j.generation == 0) {
          size = std::min<size_t>(size, 4);  // measure the cost on small requests first
        }
        const size_t rounded = (size + 7) / 8 * 8;
        if ((pending + rounded - 1) / rounded >= spread) size = rounded;
        if (j.batch_size > 0) size = static_cast<size_t>(j.batch_size);
        return std::min(size, pending);
      };
      size_t size = sized(free_threads);
      // Queueing a second request behind a running one only pays when requests are short (it
      // hides the round trip); long ones wait at the coordinator, so that whichever worker frees
      // a thread first takes the next one and no worker sits idle at the end of a generation.
      // Their size is the share of what is pending over the idle threads and the threads busy
      // with this job (they come back for more), fixed at the job's first request of the call:
      // sized anew for every request over every thread with room, the shares shrank as the
      // generation went out (at 64 one-thread workers and 256 candidates of 10 ms, requests of
      // 4, then 3, 2 and 1, and a second round for the rest: 60-67 % against 71-81 % with one
      // request of 4 per worker); sized over the idle threads alone, a worker answering on its
      // own took the whole rest of a generation while the others were about to be free.
      const bool long_requests = j.cost_per_candidate_s * static_cast<double>(size) >= kShortRequestSeconds;
      if (long_requests) {
        if (idle_threads == 0) continue;
        auto [share, fresh] = long_size.try_emplace(jid, 0);
        if (fresh) {
          int busy = 0;
          for (const auto& [rid, r] : requests_) {
            if (r.job != jid) continue;
            auto w = workers_.find(r.worker);
            busy += w != workers_.end() && Eligible(w->second, r.worker, j) ? 1 : 0;
          }
          share->second = sized(idle_threads + busy);
        }
        size = std::min(share->second, pending);
      }
      int best_free = 0;
      Worker* to = nullptr;
      const std::string* to_id = nullptr;
      for (auto& [id, w] : workers_) {
        if (!Eligible(w, id, j)) continue;
        const int limit = long_requests ? static_cast<int>(std::min(w.threads, w.capacity)) : static_cast<int>(w.capacity);
        const int free = limit - w.in_flight;
        if (free > best_free) {
          best_free = free;
          to = &w;
          to_id = &id;
        }
      }
      if (!to) continue;
      // Between clients, the one that has had the fewest candidates goes first; between equals
      // (and a client's own jobs), the one whose last turn is the oldest: round-robin.
      const uint64_t load = served_[j.client];
      if (job && (load > chosen_load || (load == chosen_load && j.ticket >= job->ticket))) continue;
      job = &j;
      job_id = &jid;
      target = to;
      target_id = to_id;
      n = size;
      chosen_load = load;
    }
    if (audit_sent) continue;
    if (job) job->ticket = ++tickets_;
    if (!job) return out;
    TUNER_CHECK(n > 0 && target != nullptr, "a request is sized and addressed before it is sent");
    Request req;
    req.id = next_request_++;
    req.job = *job_id;
    req.worker = *target_id;
    req.generation = job->generation;
    for (uint32_t i = 0; i < job->candidates.size() && req.index.size() < n; ++i) {
      if (job->candidates[i].state == Work::Slot::kPending) req.index.push_back(i);
    }
    req.sent = now;
    req.deadline = DeadlineOf(*job, n, now);
    int attempt = 0;
    for (uint32_t i : req.index) {
      Work::Candidate& s = job->candidates[i];
      s.state = Work::Slot::kAssigned;
      s.request = req.id;
      attempt = std::max(attempt, s.attempts + s.losses);
    }
    req.attempt = static_cast<uint32_t>(attempt);
    target->in_flight += 1;
    requests_[req.id] = req;
    Track(req, +1);
    out.push_back(std::move(req));
  }
}

void Dispatcher::Unsent(const Request& req) { Lose(req, false); }

}  // namespace service
