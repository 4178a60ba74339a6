// Reading and validating tuning jobs and scenarios written in protobuf text format
// (idl/job.proto), and turning them into the pure libraries' types. Every error names the field
// and the value (or the line and column of a syntax error).
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "job.pb.h"
#include "quadsim/scenario.h"

namespace jobspec {

// Parses text format; throws std::invalid_argument("<origin>:<line>:<col>: <message>") on a
// syntax error or an unknown field.
tuner::v1::JobSpec ParseJobText(const std::string& text, const std::string& origin);
tuner::v1::Scenario ParseScenarioText(const std::string& text, const std::string& origin);
// The job text with its optimizer.start set to `start` (a parameter file's values: the free ones
// or all 72), in text format again (comments do not survive). Throws as ParseJobText.
std::string WithStart(const std::string& job_text, const std::string& origin, const std::vector<double>& start);
// The limit on every file a tool reads (job, scenario and parameter files): 16 MiB.
constexpr size_t kMaxInputFileBytes = size_t{16} << 20;
// Reads a whole file; throws std::invalid_argument naming the file when it cannot be opened or is
// larger than max_bytes.
std::string ReadFile(const std::string& path, size_t max_bytes = kMaxInputFileBytes);

// Applies the defaults of spec §2-6 and validates; `field` prefixes error messages. The scenario's
// controller { } starts from `controller_defaults` (a job's own controller { }).
quadsim::Scenario ToScenario(const tuner::v1::Scenario& pb, const std::string& field,
                             const quadsim::ControllerOptions& controller_defaults = {});
// Sets the controller options that `c` gives; `owner` ("scenario[i]", or empty for a job's own
// controller { }) prefixes error messages.
void ApplyControllerOptions(const tuner::v1::ControllerOptions& c, const std::string& owner,
                            quadsim::ControllerOptions* out);

}  // namespace jobspec

#include "optim/optimizer.h"
#include "tuning/tuning_problem.h"

namespace jobspec {

// What one job may ask of the service (docs/job-spec.md, "Limits"). A job beyond one is rejected
// with the limit and the value named. The defaults keep a coordinator of a few hundred MB and a
// worker within about 1 GiB per job; a coordinator can raise or lower them (its --max-* options).
struct JobLimits {
  uint32_t max_population = 20000;
  uint32_t max_scenarios = 64;  // tuned-for and held-out scenarios together, as written
  // ... and once each uncertainty { } is drawn: every draw is a flight and, at the end, an analysis.
  uint32_t max_flown_scenarios = 2000;
  // Integration steps of one candidate's evaluation, summed over the scenarios (5e6: 5000 s of
  // flight at dt = 1 ms, about half a second of one core).
  uint64_t max_steps_per_candidate = 5'000'000;
  // Integration steps of the whole job: candidates it may evaluate (population x generations,
  // or max_evaluations when smaller) x steps per candidate. 1e12 is about a day of 16 cores.
  double max_job_steps = 1e12;
  // Memory a worker prepares for the job's scenarios (reference, noise and wind tables).
  uint64_t max_table_bytes = uint64_t{1} << 30;
  // Every string of the job (names, presets): at most this many bytes, and valid UTF-8.
  uint32_t max_string_bytes = 1024;

  // No limit on cost: what a worker applies to the jobs a coordinator has admitted, keeping only
  // the memory it would prepare (`table_bytes`) and the string checks.
  static JobLimits ForWorker(uint64_t table_bytes) {
    JobLimits l;
    l.max_population = UINT32_MAX;
    l.max_scenarios = UINT32_MAX;
    l.max_flown_scenarios = UINT32_MAX;
    l.max_steps_per_candidate = UINT64_MAX;
    l.max_job_steps = INFINITY;
    l.max_table_bytes = table_bytes;
    return l;
  }
};

// The whole job: defaults of spec §8-9 and docs/job-spec.md applied, every field validated,
// within `limits`. The one validation that client, coordinator and worker all run. Throws
// std::invalid_argument naming the field and the value.
tuning::TuningJob ToTuningJob(const tuner::v1::JobSpec& pb, const JobLimits& limits = JobLimits{});

// Throws std::invalid_argument naming the field when a string anywhere in `m` is not valid UTF-8
// or is longer than `max_bytes` (a protobuf string that is not UTF-8 does not even parse on the
// other side of the wire).
void CheckStrings(const google::protobuf::Message& m, const std::string& path, size_t max_bytes);

// Bytes of the tables quadsim::Prepare builds for a scenario (to check before building them).
uint64_t PreparedTableBytes(const quadsim::Scenario& s);

// The optimizer message alone, defaults applied and validated (ToTuningJob uses it).
optim::OptimizerOptions ToOptimizerOptions(const tuner::v1::OptimizerSpec& pb);
// A warm start's values (optimizer.start: the space's free values, or all 72, of which the free
// ones are taken) as the free vector the optimiser starts from; throws std::invalid_argument naming
// a count or a value that does not fit the space. ToTuningJob applies it.
void ResolveStart(const quadsim::TuningSpace& space, optim::OptimizerOptions& optimizer);
// Parses the text format of an OptimizerSpec (the inside of `optimizer { ... }`).
tuner::v1::OptimizerSpec ParseOptimizerText(const std::string& text, const std::string& origin);

}  // namespace jobspec
