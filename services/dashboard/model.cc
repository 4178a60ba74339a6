#include "dashboard/model.h"

#include <algorithm>

#include <google/protobuf/util/json_util.h>

#include "common/job_state.h"
#include "common/json_writer.h"
#include "report/job_text.h"

namespace dashboard {

void Model::OnStatus(const tuner::v1::JobStatus& m, int64_t source_time_ns) {
  // A job's progress or spec can arrive before its first status.
  JobView& v = jobs_[m.job_id()];
  if (v.first_status_ns == 0) {
    v.first_status_ns = source_time_ns;
    v.first_state = m.state();
    v.first_elapsed_s = m.elapsed_s();
  }
  v.last_status_ns = source_time_ns;
  if (common::IsTerminal(m.state()) && v.end_status_ns == 0) v.end_status_ns = source_time_ns;
  v.status = m;
  ++version_;
}

GenerationPoint GenerationPoint::Of(const tuner::v1::GenerationRecord& g) {
  GenerationPoint p{g.generation(), g.best_f(), g.mean_f(), g.infeasible()};
  if (g.has_best_feasible_f()) p.best_feasible_f = g.best_feasible_f();
  if (g.has_best_infeasible_f()) p.best_infeasible_f = g.best_infeasible_f();
  // A record from before the split carries only the ranking's best: shown as it was.
  if (!g.has_best_feasible_f() && !g.has_best_infeasible_f()) p.best_feasible_f = g.best_f();
  return p;
}

void Model::OnProgress(const tuner::v1::Progress& m) {
  JobView& v = jobs_[m.job_id()];
  if (v.status.job_id().empty()) v.status.set_job_id(m.job_id());
  v.progress = m;
  const tuner::v1::GenerationRecord& g = m.latest();
  if (g.generation() > 0) v.history[g.generation()] = GenerationPoint::Of(g);
  ++version_;
}

void Model::OnResult(const tuner::v1::JobRecord& m) {
  JobView& v = jobs_[m.job_id()];
  if (v.status.job_id().empty()) v.status.set_job_id(m.job_id());
  // The result's history is complete; the progress samples seen live may have gaps.
  for (const auto& h : m.history().record()) {
    v.history[h.generation()] = GenerationPoint::Of(h);
  }
  v.result = m;
  ++version_;
}

void Model::OnSpec(const std::string& job_id, std::shared_ptr<const tuning::TuningJob> job) {
  JobView& v = jobs_[job_id];
  if (v.status.job_id().empty()) v.status.set_job_id(job_id);
  v.job = std::move(job);
  ++version_;
}

void Model::OnWorker(const tuner::v1::WorkerStatus& m, bool alive) {
  if (alive) {
    workers_[m.worker_id()] = m;
  } else {
    workers_.erase(m.worker_id());
  }
  ++version_;
}

std::vector<std::string> Model::RecentWithoutResult(size_t n) const {
  std::vector<std::pair<int64_t, std::string>> ended;
  for (const auto& [id, v] : jobs_) {
    const transport::JobState st = v.status.state();
    if (v.result || !common::EndsWithResult(st)) continue;
    ended.emplace_back(v.status.finished_unix_ms(), id);
  }
  const size_t k = std::min(n, ended.size());
  std::partial_sort(ended.begin(), ended.begin() + static_cast<std::ptrdiff_t>(k), ended.end(),
                    [](const auto& a, const auto& b) { return a > b; });
  std::vector<std::string> out;
  for (size_t i = 0; i < k; ++i) out.push_back(ended[i].second);
  return out;
}

const JobView* Model::Job(const std::string& id) const {
  auto it = jobs_.find(id);
  return it == jobs_.end() ? nullptr : &it->second;
}

std::string Model::StateJson(int64_t now_ns) const {
  common::JsonWriter w;
  w.BeginObject();
  w.Field("now_ms", static_cast<long long>(now_ns / 1000000));
  w.Key("jobs").BeginArray();
  for (const auto& [id, v] : jobs_) {
    const auto& s = v.status;
    w.BeginObject();
    w.Field("id", id).Field("name", s.name()).Field("state", common::JobStateName(s.state()));
    w.Field("message", s.message()).Field("algorithm", s.algorithm()).Field("owner", s.owner());
    w.Field("generation", v.progress ? std::max(v.progress->latest().generation(), s.generation()) : s.generation());
    w.Field("generations", s.generations()).Field("evaluations", s.evaluations()).Field("best_f", s.best_f());
    w.Field("evals_per_s", s.evals_per_s()).Field("elapsed_s", s.elapsed_s());
    // A job first seen queued was seen when it was submitted; one first seen later started about
    // elapsed_s before its status was written.
    const bool seen_from_start =
        v.first_state == tuner::v1::Job::QUEUED || v.first_state == tuner::v1::Job::WAITING_FOR_WORKERS;
    const long long submitted_ms =
        seen_from_start ? v.first_status_ns / 1000000
                        : static_cast<long long>(v.first_status_ns / 1000000 - v.first_elapsed_s * 1000);
    // The coordinator's own record (kept in its store) wins; the estimate serves older senders.
    if (s.submitted_unix_ms() > 0) {
      w.Field("submitted_ms", static_cast<long long>(s.submitted_unix_ms())).Field("submitted_exact", true);
    } else {
      w.Field("submitted_ms", v.first_status_ns ? submitted_ms : 0LL).Field("submitted_exact", seen_from_start);
    }
    w.Field("finished_ms", s.finished_unix_ms() > 0 ? static_cast<long long>(s.finished_unix_ms())
                                                   : static_cast<long long>(v.end_status_ns / 1000000));
    const int population = v.job ? v.job->optimizer.population : 0;
    w.Field("population", population);
    w.Key("history").BeginArray();
    for (const auto& [g, p] : v.history) {
      // [generation, best feasible f, mean f, feasible share, best infeasible f] (null: none)
      w.BeginArray().Value(g).Value(p.best_feasible_f).Value(p.mean_f);
      if (population > 0) {
        w.Value(1.0 - static_cast<double>(p.infeasible) / population);
      } else {
        w.Value(NAN);
      }
      w.Value(p.best_infeasible_f);
      w.EndArray();
    }
    w.EndArray();
    std::vector<std::string> names;
    if (v.result) names.assign(v.result->free_names().begin(), v.result->free_names().end());
    if (names.empty() && v.job) names = v.job->space.FreeNames();
    w.ArrayField("free_names", names);
    std::vector<double> best_x;
    if (v.result && v.result->has_best()) {
      best_x.assign(v.result->best_x().begin(), v.result->best_x().end());
    } else if (v.progress) {
      best_x.assign(v.progress->latest().best_x().begin(), v.progress->latest().best_x().end());
    }
    w.ArrayField("best_x", best_x);
    std::vector<double> lower, upper;
    if (v.progress) {
      lower.assign(v.progress->latest().box_lower().begin(), v.progress->latest().box_lower().end());
      upper.assign(v.progress->latest().box_upper().begin(), v.progress->latest().box_upper().end());
    }
    if (lower.empty() && v.job) {
      lower = v.job->space.FreeLower();
      upper = v.job->space.FreeUpper();
    }
    w.ArrayField("box_lower", lower).ArrayField("box_upper", upper);
    if (v.job) {
      const auto l0 = v.job->space.FreeLower(), u0 = v.job->space.FreeUpper();
      w.ArrayField("space_lower", l0).ArrayField("space_upper", u0);
      w.Key("scenarios").BeginArray();
      for (const auto& sc : v.job->scenarios) w.Value(sc.name);
      w.EndArray();
    }
    w.Field("has_spec", v.job != nullptr);
    w.Field("has_result", v.result.has_value());
    if (v.result) {
      w.Field("reason", v.result->reason()).Field("result_best_f", v.result->best_f());
      // The result's first line, as tunectl prints it (report/job_text.h).
      if (v.result->has_verdict()) {
        w.Field("verdict", report::VerdictLine(v.result->verdict())).Field("feasible", v.result->verdict().feasible());
      }
      std::string metrics;
      (void)google::protobuf::util::MessageToJsonString(v.result->metrics(), &metrics);
      w.RawField("metrics", metrics);
    }
    w.EndObject();
  }
  w.EndArray();
  w.Key("workers").BeginArray();
  for (const auto& [id, k] : workers_) {
    w.BeginObject();
    w.Field("id", id).Field("host", k.host()).Field("threads", k.threads()).Field("capacity", k.capacity());
    w.Field("busy", k.in_flight()).Field("evaluated", k.evaluated());
    w.EndObject();
  }
  w.EndArray();
  w.EndObject();
  return w.str();
}

}  // namespace dashboard
