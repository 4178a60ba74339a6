// What the service derives from the libraries' types for its records.
#pragma once

#include <google/protobuf/struct.pb.h>

#include <string>

#include "quadsim/evaluate.h"
#include "tuning/tuning_problem.h"

namespace service {

// The partition in which a worker receives its requests.
std::string WorkerPartition(const std::string& worker_id);

// Full metrics (Table 3, certificate, ...) of one parameter vector on every scenario of a job,
// one object per scenario (docs/interface.md); `text` receives the same as tables.
google::protobuf::ListValue DetailedMetrics(const tuning::TuningJob& job, const quadsim::Params& params,
                                            std::string* text);

}  // namespace service
