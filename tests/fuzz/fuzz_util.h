// Shared by the fuzz targets: what the service does with a job once it is accepted, at a cost
// bounded for a fuzzer (an input must take milliseconds, not the minutes a real job may).
#pragma once

#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <vector>

#include <google/protobuf/stubs/logging.h>

#include "jobspec/jobspec.h"
#include "optim/optimizer.h"
#include "quadsim/evaluate.h"
#include "tuning/tuning_problem.h"

namespace fuzz {

// Simulation steps above which a fuzz input is validated but not simulated. Accepted jobs of
// more steps are valid (up to the limits of the job spec); they are only too slow to fuzz.
constexpr long kMaxPreparedSteps = 20000;
constexpr long kMaxSimulatedSteps = 4000;

// libprotobuf logs every string that is not UTF-8 it meets while parsing binary input; a fuzzer
// meets millions. Refusals are the targets' business, so the log is silenced.
inline const bool kQuietProtobuf = [] {
  google::protobuf::SetLogHandler([](google::protobuf::LogLevel, const char*, int, const std::string&) {});
  return true;
}();

// An invariant the fuzz target checks failed: report and abort (libFuzzer keeps the input).
[[noreturn]] inline void Broken(const std::string& what) {
  std::fprintf(stderr, "fuzz invariant broken: %s\n", what.c_str());
  std::abort();
}

inline long TotalSteps(const std::vector<quadsim::Scenario>& scenarios) {
  long n = 0;
  for (const auto& s : scenarios) n += s.NumSteps();
  return n;
}

// The coordinator's and the workers' handling of a validated job, small enough to run: the
// optimiser is built from the job (the coordinator would refuse the job if this threw), and
// when the job is short the workers' tables are prepared and the first candidate is scored the
// way the service scores it.
inline void ExerciseJob(const tuning::TuningJob& job) {
  std::vector<optim::Vector> first;
  try {
    optim::Optimizer opt(job.optimizer, job.space.FreeLower(), job.space.FreeUpper());
    if (!opt.Finished() && static_cast<long>(job.optimizer.population) * job.space.NumFree() <= 100000) {
      first = {opt.Ask().front()};
    }
  } catch (const std::invalid_argument& e) {
    Broken(std::string("a validated job's optimiser cannot be built: ") + e.what());
  }
  const long steps = TotalSteps(job.scenarios) + TotalSteps(job.holdout);
  if (steps > kMaxPreparedSteps) return;
  for (const auto& s : job.holdout) quadsim::Prepare(s);
  const tuning::TuningProblem problem(job);
  if (steps > kMaxSimulatedSteps || first.empty()) return;
  const optim::Evaluation e = problem.Evaluate(first.front());
  (void)e;
}

}  // namespace fuzz
