// What the tuned controller must achieve besides a low f: the objective's limits and penalties
// (docs/model.md, "Objective"), with the table of its per-flight terms that every reader of the
// objective walks (the job-file parser, validation, the feasibility check, the penalties, the
// fingerprint), so that a term is named once.
#pragma once

#include <cmath>
#include <string>
#include <vector>

#include "quadsim/evaluate.h"
#include "quadsim/scenario.h"

namespace tuning {

// Limits are feasibility constraints: a candidate beyond one is infeasible with a violation that
// measures the distance, so the feasibility rules of spec §9 steer towards them. Penalties are
// added to each scenario's f. Infinity / 0 disable. The presets are "paper-itae" (the paper's pure
// objective: nothing but divergence is a constraint) and "engineering" (the default; see
// docs/model.md for the evidence behind its values).
struct ObjectiveSpec {
  std::string preset = "engineering";
  double max_overshoot_pct = 10;  // worst step-segment overshoot, every scenario
  double max_settling_s = INFINITY;
  double max_tilt_rad = INFINITY;
  double max_saturation_fraction = INFINITY;
  // Closed-loop linearisation at hover (services/stability) of every scenario's plant: spectral
  // abscissa <= -stability_margin_per_s and least-damped mode's damping ratio >= min_damping_ratio.
  bool require_stable_hover = true;
  double stability_margin_per_s = 0.02;
  double min_damping_ratio = 0.1;
  double overshoot_penalty_per_pct = 0;
  double settling_penalty_per_s = 0;
  double tilt_penalty_per_rad = 0;
  double saturation_penalty = 0;  // per unit of saturated fraction
  // Classical margins at the plant input at hover (stability/margins.h), on every loop of every
  // scenario's plant; 0 (or +infinity for the peak) is no limit. The margins are computed only
  // when one is set.
  double min_gain_margin_db = 0;      // both directions
  double min_phase_margin_deg = 0;
  double min_delay_margin_ms = 0;
  double min_disk_margin = 0;         // symmetric alpha
  double max_sensitivity_peak = INFINITY;
  bool HasMarginLimits() const {
    return min_gain_margin_db > 0 || min_phase_margin_deg > 0 || min_delay_margin_ms > 0 || min_disk_margin > 0 ||
           std::isfinite(max_sensitivity_peak);
  }

  static ObjectiveSpec Preset(const std::string& name);  // throws std::invalid_argument
  bool HasLimits() const;
  void Validate() const;
};

// One term of the objective measured on every flight: the metric, its limit and its penalty, and
// the scale that turns an excess over the limit into a violation (dimensionless, so that terms
// in different units add up).
struct FlightTerm {
  const char* name;           // as a person reads it: "worst step overshoot"
  const char* unit;           // of the metric and its limit
  const char* limit_field;    // the tuner.v1.Objective field of the limit (and ObjectiveSpec's)
  const char* penalty_field;  // ... of the penalty per unit of the metric
  double quadsim::Metrics::*metric;
  double ObjectiveSpec::*limit;
  double ObjectiveSpec::*penalty;
  double (*scale)(const quadsim::Scenario& flown);
};

// In the order the violation and the penalties add them up (which fixes their bits).
const std::vector<FlightTerm>& FlightTerms();

}  // namespace tuning
