// Renderings of the closed-loop stability analysis (services/stability) as JSON and text.
#pragma once

#include <string>

#include "common/json_writer.h"
#include "stability/stability.h"

namespace report {

// The stability object: the linearisation at hover and along the reference, the channel
// polynomials with Routh-Hurwitz, and Theorem 1's per-channel sector condition.
void WriteStabilityJson(common::JsonWriter& w, const stability::StabilityReport& r);
std::string StabilityTable(const stability::StabilityReport& r);
// One line: "closed-loop stable at hover (spectral abscissa -0.066 1/s, ...)" or "UNSTABLE ...".
std::string StabilityVerdict(const stability::StabilityReport& r);

}  // namespace report
