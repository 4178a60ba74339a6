// Tuning over a family of aircraft (docs/model.md "Uncertainty"): a scenario's plant drawn
// `samples` times within given tolerances, every candidate flying the same draws on every worker,
// and the draws' scores combined by the worst, the mean or the CVaR.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "quadsim/scenario.h"

namespace tuning {

// How the scores of one scenario's draws make the scenario's score.
enum class DrawAggregate {
  kWorst,  // the largest f
  kMean,   // the mean f
  kCvar,   // the mean of the worst ceil(alpha n) f (conditional value at risk)
};
const char* DrawAggregateName(DrawAggregate a);
DrawAggregate ParseDrawAggregate(const std::string& name);  // throws std::invalid_argument

// The tolerances of one scenario's plant. Each draw multiplies the mass, each principal inertia,
// every rotor's thrust coefficient and both motor time constants by 1 + u pct / 100 with u uniform
// on [-1, 1] (one u per quantity, per draw), and adds a uniform whole number of control periods in
// [0, delay_periods] to the measurement delay. The controller keeps believing the nominal vehicle.
struct Uncertainty {
  double mass_pct = 0, inertia_pct = 0, thrust_coeff_pct = 0, motor_tau_pct = 0;
  int delay_periods = 0;
  int samples = 0;  // 0: no uncertainty (the scenario flies its nominal plant only)
  std::uint64_t seed = 1;
  DrawAggregate aggregate = DrawAggregate::kWorst;
  double cvar_alpha = 0.25;
  // Throws std::invalid_argument naming `field` and the value.
  void Validate(const std::string& field) const;
};

// The draws of `nominal`: `samples` scenarios named "<name> draw k/n", each the nominal scenario
// with a drawn plant and the nominal vehicle as the controller's model (ControllerOptions::model),
// from std::mt19937_64 seeded with `seed` (the same numbers on every platform).
std::vector<quadsim::Scenario> DrawScenarios(const quadsim::Scenario& nominal, const Uncertainty& u);

// The group of draws that stands for one scenario of the job: scenarios [first, first + count).
struct DrawGroup {
  std::string name;
  int first = 0, count = 0;
  DrawAggregate aggregate = DrawAggregate::kWorst;
  double cvar_alpha = 0.25;
};

// The group's score from its draws' f (in the order of the draws).
double AggregateDraws(const DrawGroup& g, const std::vector<double>& f);

}  // namespace tuning
