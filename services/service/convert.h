// Conversions between the service's messages, the stored records and the libraries' types.
#pragma once

#include <string>

#include "quadsim/evaluate.h"
#include "store.pb.h"
#include "transport/messages.h"
#include "tuning/tuning_problem.h"

namespace service {

// The partition in which a worker receives its requests.
std::string WorkerPartition(const std::string& worker_id);

tuner::v1::GenerationRecord ToRecord(const transport::GenerationRecordMsg& r);
transport::GenerationRecordMsg FromRecord(const tuner::v1::GenerationRecord& r);
transport::JobResultMsg FromRecord(const tuner::v1::JobRecord& r);

// Full metrics (Table 3, certificate, ...) of one parameter vector on every scenario of a job,
// as a JSON array with one object per scenario.
// `text` receives the same as tables.
std::string DetailedMetricsJson(const tuning::TuningJob& job, const quadsim::Params& params, std::string* text);

}  // namespace service
