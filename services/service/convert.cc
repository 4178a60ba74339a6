#include "service/convert.h"

#include "common/json_writer.h"
#include "report/report.h"
#include "report/stability_report.h"
#include "stability/stability.h"

namespace service {

std::string WorkerPartition(const std::string& worker_id) { return "tuner.worker." + worker_id; }

tuner::v1::GenerationRecord ToRecord(const transport::GenerationRecordMsg& r) {
  tuner::v1::GenerationRecord g;
  g.set_generation(r.generation);
  g.set_best_f(r.best_f);
  g.set_mean_f(r.mean_f);
  g.set_std_f(r.std_f);
  g.set_evaluations(r.evaluations);
  g.set_elapsed_s(r.elapsed_s);
  g.set_infeasible(r.infeasible);
  return g;
}

transport::GenerationRecordMsg FromRecord(const tuner::v1::GenerationRecord& g) {
  return {g.generation(), g.best_f(), g.mean_f(), g.std_f(), g.evaluations(), g.elapsed_s(), g.infeasible()};
}

transport::JobResultMsg FromRecord(const tuner::v1::JobRecord& r) {
  transport::JobResultMsg m;
  m.job_id = r.job_id();
  m.name = r.name();
  m.reason = r.reason();
  m.state = static_cast<transport::JobState>(r.state());
  m.has_best = r.has_best();
  m.best_f = r.best_f();
  m.best_x.assign(r.best_x().begin(), r.best_x().end());
  m.free_names.assign(r.free_names().begin(), r.free_names().end());
  m.best_params.assign(r.best_params().begin(), r.best_params().end());
  m.tuning_preset = r.tuning_preset();
  m.metrics_json = r.metrics_json();
  m.metrics_text = r.metrics_text();
  for (const auto& g : r.history().record()) m.history.push_back(FromRecord(g));
  m.evaluations = r.evaluations();
  m.elapsed_s = r.elapsed_s();
  m.failed_requests = r.failed_requests();
  m.lost_requests = r.lost_requests();
  m.failures.assign(r.failures().begin(), r.failures().end());
  return m;
}

std::string DetailedMetricsJson(const tuning::TuningJob& job, const quadsim::Params& params, std::string* text) {
  common::JsonWriter w;
  w.BeginArray();
  text->clear();
  // Tuned-for scenarios first, then the held-out ones the job reports robustness on.
  auto one = [&](const quadsim::Scenario& s, bool holdout) {
    const auto ps = quadsim::Prepare(s);
    const quadsim::DetailedResult r = quadsim::EvaluateDetailed(*ps, params, false);
    stability::LinearOptions lin;
    lin.reference_points = 21;
    const stability::StabilityReport stab = stability::Analyze(s, params, lin);
    w.BeginObject();
    w.Field("scenario", s.name);
    w.Field("holdout", holdout);
    w.Key("result");
    report::WriteDetailedJson(w, r);
    w.Key("stability");
    report::WriteStabilityJson(w, stab);
    w.EndObject();
    *text += std::string(holdout ? "held-out scenario " : "scenario ") + s.name + "\n" + report::DetailedTable(r) +
             "\n" + report::StabilityTable(stab) + "\n";
  };
  for (const quadsim::Scenario& s : job.scenarios) one(s, false);
  for (const quadsim::Scenario& s : job.holdout) one(s, true);
  w.EndArray();
  return w.str();
}

}  // namespace service
