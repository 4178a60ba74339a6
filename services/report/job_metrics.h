// The detailed metrics of a job's result: what a tuned parameter vector does on every scenario of
// the job, tuned-for and held-out.
#pragma once

#include <google/protobuf/struct.pb.h>

#include <string>
#include <vector>

#include "quadsim/evaluate.h"
#include "service.pb.h"
#include "tuning/tuning_problem.h"

namespace report {

// Full metrics (Table 3, stability analysis, ...) of one parameter vector on every scenario of a
// job, one object per scenario (docs/interface.md); `text` receives the same as tables.
// `tuned`, when given, receives the metrics of each tuned-for scenario, in the job's order.
// One line per group of drawn plants (TuningJob::groups): f and the worst step overshoot over the
// draws (min, median, max) and how many diverged, from the per-scenario metrics of the job's order.
std::string DrawSpreadText(const tuning::TuningJob& job, const std::vector<quadsim::Metrics>& per_scenario);
google::protobuf::ListValue JobMetrics(const tuning::TuningJob& job, const quadsim::Params& params, std::string* text,
                                       std::vector<quadsim::Metrics>* tuned = nullptr);

// Whether `params` meets the job's limits, limit by limit, from the tuned scenarios' metrics: the
// objective's table of flight terms (tuning/objective.h; the worst scenario each) and its hover
// stability limits, by the same computation that scores a candidate (tuning::CheckQuality).
tuner::v1::Verdict VerdictOf(const tuning::TuningJob& job, const quadsim::Params& params,
                             const std::vector<quadsim::Metrics>& tuned);

// The result's detailed metrics and their text, its verdict and the controller options of its
// first scenario, of the record's best_params (none without a best).
void AddJobMetrics(const tuning::TuningJob& job, tuner::v1::JobRecord& record);

}  // namespace report
