// Renderings of the closed-loop stability analysis (services/stability) as JSON and text.
#pragma once

#include <string>

#include "common/json_writer.h"
#include "quadsim/evaluate.h"
#include "quadsim/scenario.h"
#include "stability/stability.h"

namespace report {

// The stability object: the linearisation at hover and along the reference, the channel
// polynomials with Routh-Hurwitz, and Theorem 1's per-channel sector condition.
void WriteStabilityJson(common::JsonWriter& w, const stability::StabilityReport& r);
std::string StabilityTable(const stability::StabilityReport& r);
// The margins at the plant input, a loop per line (GM down as the dB the gain may lose).
std::string MarginsTable(const std::array<stability::LoopMargins, stability::kNumPlantInputs>& margins);
// One line: "closed-loop stable at hover (spectral abscissa -0.066 1/s, ...)" or "UNSTABLE ...".
std::string StabilityVerdict(const stability::StabilityReport& r);

// quadsim --json: the scenario's time base, the flight's detailed result and the stability analysis.
// What the scenario flew: the plant with its rotors, the firmware's rate, delay and filters, and
// the model the controller believed.
// The same in one line of text.
std::string FlownText(const quadsim::Scenario& scenario);
void WriteFlownJson(common::JsonWriter& w, const quadsim::Scenario& scenario);
std::string FlightJson(const quadsim::Scenario& scenario, const quadsim::DetailedResult& r,
                       const stability::StabilityReport& stability);

}  // namespace report
