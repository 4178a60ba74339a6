// The detailed metrics of a job's result: what a tuned parameter vector does on every scenario of
// the job, tuned-for and held-out.
#pragma once

#include <google/protobuf/struct.pb.h>

#include <string>

#include "quadsim/evaluate.h"
#include "service.pb.h"
#include "tuning/tuning_problem.h"

namespace report {

// Full metrics (Table 3, stability analysis, ...) of one parameter vector on every scenario of a
// job, one object per scenario (docs/interface.md); `text` receives the same as tables.
google::protobuf::ListValue JobMetrics(const tuning::TuningJob& job, const quadsim::Params& params, std::string* text);

// The result's detailed metrics and their text, of the record's best_params (none without a best).
void AddJobMetrics(const tuning::TuningJob& job, tuner::v1::JobRecord& record);

}  // namespace report
