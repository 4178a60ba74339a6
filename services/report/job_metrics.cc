#include "report/job_metrics.h"

#include <google/protobuf/util/json_util.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "common/check.h"
#include "common/json_writer.h"
#include "report/export.h"
#include "report/report.h"
#include "report/stability_report.h"
#include "stability/stability.h"
#include "tuning/objective.h"

namespace report {

std::string DrawSpreadText(const tuning::TuningJob& job, const std::vector<quadsim::Metrics>& per_scenario) {
  std::string out;
  char buf[400];
  for (const tuning::DrawGroup& g : job.groups) {
    std::vector<double> f, overshoot;
    int diverged = 0;
    for (int k = g.first; k < g.first + g.count && k < static_cast<int>(per_scenario.size()); ++k) {
      const quadsim::Metrics& m = per_scenario[static_cast<size_t>(k)];
      f.push_back(m.f);
      overshoot.push_back(m.max_overshoot_pct);
      diverged += m.status == quadsim::SimStatus::kOk ? 0 : 1;
    }
    if (f.empty()) continue;
    std::vector<double> fs = f, os = overshoot;
    std::sort(fs.begin(), fs.end());
    std::sort(os.begin(), os.end());
    std::snprintf(buf, sizeof buf,
                  "scenario %s over its %d drawn plants (scored by the %s%s): f (eq. 29, before penalties) min %.6g, median %.6g, max %.6g; "
                  "worst step overshoot min %.3g %%, median %.3g %%, max %.3g %%; %d diverged\n",
                  g.name.c_str(), g.count, tuning::DrawAggregateName(g.aggregate),
                  g.aggregate == tuning::DrawAggregate::kCvar ? (" at alpha " + std::to_string(g.cvar_alpha)).c_str() : "",
                  fs.front(), fs[fs.size() / 2], fs.back(), os.front(), os[os.size() / 2], os.back(), diverged);
    out += buf;
  }
  return out;
}

google::protobuf::ListValue JobMetrics(const tuning::TuningJob& job, const quadsim::Params& params, std::string* text,
                                       std::vector<quadsim::Metrics>* tuned) {
  common::JsonWriter w;
  w.BeginArray();
  text->clear();
  // Tuned-for scenarios first, then the held-out ones the job reports robustness on.
  auto one = [&](const quadsim::Scenario& s, bool holdout) {
    const quadsim::DetailedResult r = quadsim::EvaluateDetailed(*quadsim::Prepare(s), params, false);
    if (tuned && !holdout) tuned->push_back(r.metrics);
    stability::LinearOptions lin;
    lin.reference_points = 21;
    const stability::StabilityReport stab = stability::Analyze(s, params, lin);
    w.BeginObject();
    w.Field("scenario", s.name);
    w.Field("holdout", holdout);
    w.Key("flown");
    WriteFlownJson(w, s);
    w.Key("result");
    WriteDetailedJson(w, r);
    w.Key("stability");
    WriteStabilityJson(w, stab);
    w.EndObject();
    *text += std::string(holdout ? "held-out scenario " : "scenario ") + s.name + "\n" + FlownText(s) + DetailedTable(r) + "\n" +
             StabilityTable(stab) + "\n";
  };
  for (const quadsim::Scenario& s : job.scenarios) one(s, false);
  for (const quadsim::Scenario& s : job.holdout) one(s, true);
  w.EndArray();
  // The spread over each scenario's drawn plants, ahead of the draws one by one.
  std::vector<quadsim::Metrics> flown;
  if (!job.groups.empty()) {
    if (!tuned) {
      for (const quadsim::Scenario& s : job.scenarios) flown.push_back(quadsim::EvaluateOne(*quadsim::Prepare(s), params));
    }
    *text = DrawSpreadText(job, tuned ? *tuned : flown) + "\n" + *text;
  }
  google::protobuf::ListValue out;
  const auto st = google::protobuf::util::JsonStringToMessage(w.str(), &out);
  TUNER_CHECK(st.ok(), "the detailed metrics are JSON");
  return out;
}

tuner::v1::Verdict VerdictOf(const tuning::TuningJob& job, const quadsim::Params& params,
                             const std::vector<quadsim::Metrics>& tuned) {
  tuner::v1::Verdict v;
  const tuning::ObjectiveSpec& o = job.objective;
  // Binding: violated, or met with less than a tenth of the bound to spare.
  auto add = [&](const std::string& name, const char* unit, double value, bool at_most, double bound,
                 const std::string& scenario) {
    tuner::v1::LimitCheck* c = v.add_limits();
    c->set_name(name);
    c->set_unit(unit);
    c->set_value(value);
    c->set_comparison(at_most ? "<=" : ">=");
    c->set_bound(bound);
    c->set_met(at_most ? value <= bound : value >= bound);
    c->set_binding(!c->met() || std::abs(bound - value) < 0.1 * std::abs(bound));
    c->set_scenario(scenario);
  };
  for (size_t s = 0; s < tuned.size() && s < job.scenarios.size(); ++s) {
    if (tuned[s].status != quadsim::SimStatus::kOk) v.add_diverged(job.scenarios[s].name);
  }
  for (const tuning::FlightTerm& t : tuning::FlightTerms()) {
    const double bound = o.*t.limit;
    if (!std::isfinite(bound) || tuned.empty()) continue;
    size_t worst = 0;
    for (size_t s = 1; s < tuned.size(); ++s) worst = tuned[s].*t.metric > tuned[worst].*t.metric ? s : worst;
    add(t.name, t.unit, tuned[worst].*t.metric, true, bound, job.scenarios[worst].name);
  }
  if (o.require_stable_hover || o.HasMarginLimits()) {
    const tuning::QualityCheck q = tuning::CheckQuality(job, params, tuned);
    if (o.require_stable_hover) {
      add("hover spectral abscissa", "1/s", q.spectral_abscissa, true, -o.stability_margin_per_s, "");
      add("hover least damping ratio", "", q.min_damping_ratio, false, o.min_damping_ratio, "");
    }
    if (o.min_gain_margin_db > 0) add("least gain margin", "dB", q.gain_margin_db, false, o.min_gain_margin_db, "");
    if (o.min_phase_margin_deg > 0) add("least phase margin", "deg", q.phase_margin_deg, false, o.min_phase_margin_deg, "");
    if (o.min_delay_margin_ms > 0) add("least delay margin", "ms", q.delay_margin_ms, false, o.min_delay_margin_ms, "");
    if (o.min_disk_margin > 0) add("least disk margin", "", q.disk_margin, false, o.min_disk_margin, "");
    if (std::isfinite(o.max_sensitivity_peak)) {
      add("largest sensitivity peak", "", q.sensitivity_peak, true, o.max_sensitivity_peak, "");
    }
  }
  bool feasible = v.diverged_size() == 0;
  for (const auto& c : v.limits()) feasible = feasible && c.met();
  v.set_feasible(feasible);
  return v;
}

void AddJobMetrics(const tuning::TuningJob& job, tuner::v1::JobRecord& record) {
  if (!record.has_best()) return;
  quadsim::Params params{};
  TUNER_CHECK(static_cast<size_t>(record.best_params_size()) == params.size(), "a result holds all the parameters");
  std::copy(record.best_params().begin(), record.best_params().end(), params.begin());
  std::string text;
  if (!job.scenarios.empty()) *record.mutable_controller() = ControllerOptionsOf(job.scenarios.front());
  std::vector<quadsim::Metrics> tuned;
  *record.mutable_metrics() = JobMetrics(job, params, &text, &tuned);
  *record.mutable_verdict() = VerdictOf(job, params, tuned);
  record.set_metrics_text(text);
}

}  // namespace report
