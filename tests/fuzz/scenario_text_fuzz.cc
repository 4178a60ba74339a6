// Scenario files (protobuf text, tuner.v1.Scenario) as `quadsim --scenario` reads them: parse,
// validate (jobspec::ToScenario), prepare the tables and, when short, fly the default gains.
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_util.h"
#include "jobspec/jobspec.h"
#include "quadsim/evaluate.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  quadsim::Scenario s;
  try {
    s = jobspec::ToScenario(jobspec::ParseScenarioText(text, "scenario"), "scenario");
  } catch (const std::invalid_argument&) {
    return 0;
  }
  if (s.NumSteps() > fuzz::kMaxPreparedSteps) return 0;
  const auto prepared = quadsim::Prepare(s);
  if (s.NumSteps() > fuzz::kMaxSimulatedSteps) return 0;
  static const quadsim::TuningSpace space = quadsim::TuningSpace::Preset("nlpid-gains");
  std::vector<double> mid;
  for (size_t i = 0; i < space.FreeLower().size(); ++i) mid.push_back(0.5 * (space.FreeLower()[i] + space.FreeUpper()[i]));
  const quadsim::DetailedResult r = quadsim::EvaluateDetailed(*prepared, space.Expand(mid), true);
  if (r.trace.size() > static_cast<size_t>(s.NumSteps()) + 1) fuzz::Broken("the trace is longer than the flight");
  return 0;
}
