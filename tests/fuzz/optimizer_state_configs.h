// The optimisers the optimiser-state fuzz target restores checkpoints into, shared with the seed
// writer (seeds.cc) so that the seeds are checkpoints of these very optimisers.
#pragma once

#include <vector>

#include "optim/optimizer.h"

namespace fuzz {

struct StateConfig {
  const char* algorithm;
  optim::ContractionOptions::Rule contraction;
  int population, generations, dim;
};

inline constexpr StateConfig kStateConfigs[] = {
    {"dgwoa", optim::ContractionOptions::Rule::kGuarded, 6, 12, 3},
    {"gwo", optim::ContractionOptions::Rule::kLiteral, 5, 12, 2},
    {"pso", optim::ContractionOptions::Rule::kGuarded, 4, 12, 3},
    {"pso", optim::ContractionOptions::Rule::kOff, 3, 12, 4},
};
inline constexpr int kNumStateConfigs = sizeof kStateConfigs / sizeof kStateConfigs[0];

inline optim::Optimizer MakeOptimizer(const StateConfig& c) {
  optim::OptimizerOptions o;
  o.algorithm = c.algorithm;
  o.contraction.rule = c.contraction;
  o.population = c.population;
  o.generations = c.generations;
  o.seed = 7;
  optim::Vector lower(c.dim), upper(c.dim);
  for (int d = 0; d < c.dim; ++d) {
    lower[d] = -5.0 + d;
    upper[d] = 5.0 + 2.0 * d;
  }
  return optim::Optimizer(o, lower, upper);
}

// A cheap deterministic objective with every kind of outcome: ok, infeasible and failed.
inline std::vector<optim::Evaluation> Score(const std::vector<optim::Vector>& xs) {
  std::vector<optim::Evaluation> out;
  for (size_t i = 0; i < xs.size(); ++i) {
    optim::Evaluation e;
    for (double v : xs[i]) e.f += v * v;
    if (i % 5 == 3) {
      e.status = optim::EvalStatus::kFailed;
    } else if (xs[i][0] > 2.0) {
      e.status = optim::EvalStatus::kInfeasible;
      e.violation = xs[i][0] - 2.0;
    }
    out.push_back(e);
  }
  return out;
}

}  // namespace fuzz
