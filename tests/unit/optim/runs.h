// What the optimiser tests share: a run recorded batch by batch, and a small constrained problem.
#pragma once

#include <string>
#include <vector>

#include "optim/optimizer.h"

namespace optim::testing {

// The full history of a run: every batch proposed and the best after each generation.
struct History {
  std::vector<std::vector<Vector>> batches;
  std::vector<double> best;
  bool operator==(const History& o) const { return batches == o.batches && best == o.best; }
};

// Runs `opt` to its end, or for `stop_after` generations.
inline History RunAndRecord(Optimizer& opt, BatchEvaluator& ev, int stop_after = -1) {
  History h;
  int n = 0;
  while (!opt.Finished() && n != stop_after) {
    const std::vector<Vector> batch = opt.Ask();
    h.batches.push_back(batch);
    opt.Tell(ev.Evaluate(batch));
    h.best.push_back(opt.Best()->eval.f);
    ++n;
  }
  return h;
}

inline OptimizerOptions Options(const std::string& algorithm, std::uint64_t seed = 1, int pop = 20, int gens = 30) {
  OptimizerOptions o;
  o.algorithm = algorithm;
  o.seed = seed;
  o.population = pop;
  o.generations = gens;
  return o;
}

// A constrained toy problem: infeasible where x0 + x1 > 1 (violation = the excess).
class Constrained : public Problem {
 public:
  std::string Name() const override { return "constrained"; }
  int Dim() const override { return 3; }
  Vector Lower() const override { return {-5, -5, -5}; }
  Vector Upper() const override { return {5, 5, 5}; }
  Evaluation Evaluate(const Vector& x) const override {
    Evaluation e;
    e.f = (x[0] - 2) * (x[0] - 2) + (x[1] - 2) * (x[1] - 2) + x[2] * x[2];
    const double excess = x[0] + x[1] - 1;
    if (excess > 0) {
      e.violation = excess;
      e.status = EvalStatus::kInfeasible;
    }
    return e;
  }
};

}  // namespace optim::testing
