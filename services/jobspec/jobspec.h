// Reading and validating tuning jobs and scenarios written in protobuf text format
// (idl/job.proto), and turning them into the pure libraries' types. Every error names the field
// and the value (or the line and column of a syntax error).
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "job.pb.h"
#include "quadsim/scenario.h"

namespace jobspec {

// Parses text format; throws std::invalid_argument("<origin>:<line>:<col>: <message>") on a
// syntax error or an unknown field.
tuner::v1::JobSpec ParseJobText(const std::string& text, const std::string& origin);
tuner::v1::Scenario ParseScenarioText(const std::string& text, const std::string& origin);
// The limit on every file a tool reads (job, scenario and parameter files): 16 MiB.
constexpr size_t kMaxInputFileBytes = size_t{16} << 20;
// Reads a whole file; throws std::invalid_argument naming the file when it cannot be opened or is
// larger than max_bytes.
std::string ReadFile(const std::string& path, size_t max_bytes = kMaxInputFileBytes);

// Applies the defaults of spec §2-6 and validates; `field` prefixes error messages.
quadsim::Scenario ToScenario(const tuner::v1::Scenario& pb, const std::string& field);

}  // namespace jobspec

#include "optim/optimizer.h"
#include "store.pb.h"
#include "tuning/tuning_problem.h"

namespace jobspec {

// The whole job: defaults of spec §8-9 and docs/job-spec.md applied, every field validated.
// Throws std::invalid_argument naming the field and the value.
tuning::TuningJob ToTuningJob(const tuner::v1::JobSpec& pb);

// The optimizer message alone, defaults applied and validated (ToTuningJob uses it).
optim::OptimizerOptions ToOptimizerOptions(const tuner::v1::OptimizerSpec& pb);
// Parses the text format of an OptimizerSpec (the inside of `optimizer { ... }`).
tuner::v1::OptimizerSpec ParseOptimizerText(const std::string& text, const std::string& origin);

// The optimiser state as bytes (tuner.v1.OptimizerState), for the job store and for tests.
std::string EncodeState(const optim::OptimizerState& s);
optim::OptimizerState DecodeState(const std::string& bytes);

}  // namespace jobspec
