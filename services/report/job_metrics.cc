#include "report/job_metrics.h"

#include <google/protobuf/util/json_util.h>

#include <algorithm>

#include "common/check.h"
#include "common/json_writer.h"
#include "report/export.h"
#include "report/report.h"
#include "report/stability_report.h"
#include "stability/stability.h"

namespace report {

google::protobuf::ListValue JobMetrics(const tuning::TuningJob& job, const quadsim::Params& params, std::string* text) {
  common::JsonWriter w;
  w.BeginArray();
  text->clear();
  // Tuned-for scenarios first, then the held-out ones the job reports robustness on.
  auto one = [&](const quadsim::Scenario& s, bool holdout) {
    const quadsim::DetailedResult r = quadsim::EvaluateDetailed(*quadsim::Prepare(s), params, false);
    stability::LinearOptions lin;
    lin.reference_points = 21;
    const stability::StabilityReport stab = stability::Analyze(s, params, lin);
    w.BeginObject();
    w.Field("scenario", s.name);
    w.Field("holdout", holdout);
    w.Key("result");
    WriteDetailedJson(w, r);
    w.Key("stability");
    WriteStabilityJson(w, stab);
    w.EndObject();
    *text += std::string(holdout ? "held-out scenario " : "scenario ") + s.name + "\n" + DetailedTable(r) + "\n" +
             StabilityTable(stab) + "\n";
  };
  for (const quadsim::Scenario& s : job.scenarios) one(s, false);
  for (const quadsim::Scenario& s : job.holdout) one(s, true);
  w.EndArray();
  google::protobuf::ListValue out;
  const auto st = google::protobuf::util::JsonStringToMessage(w.str(), &out);
  TUNER_CHECK(st.ok(), "the detailed metrics are JSON");
  return out;
}

void AddJobMetrics(const tuning::TuningJob& job, tuner::v1::JobRecord& record) {
  if (!record.has_best()) return;
  quadsim::Params params{};
  TUNER_CHECK(static_cast<size_t>(record.best_params_size()) == params.size(), "a result holds all the parameters");
  std::copy(record.best_params().begin(), record.best_params().end(), params.begin());
  std::string text;
  if (!job.scenarios.empty()) *record.mutable_controller() = ControllerOptionsOf(job.scenarios.front());
  *record.mutable_metrics() = JobMetrics(job, params, &text);
  record.set_metrics_text(text);
}

}  // namespace report
