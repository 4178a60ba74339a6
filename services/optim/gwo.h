// The Grey Wolf Optimizer (Mirjalili et al. 2014; the paper's eqs. 14-21) in batch form: every
// wolf moves towards the three leaders alpha, beta and delta, the best three found so far
// (elitist, spec §9), with the convergence factor a falling linearly from 2 to 0 (eq. 21).
#pragma once

#include <array>
#include <optional>

#include "optim/algorithm.h"

namespace optim {

class Gwo : public Algorithm {
 public:
  Gwo(const OptimizerOptions& options, Vector lower, Vector upper) : Gwo("gwo", options, std::move(lower), std::move(upper)) {}

  // The convergence factor a used to propose generation g >= 1 (eq. 21 here).
  virtual double ConvergenceFactor(int g) const;
  // The factors a_alpha, a_beta, a_delta used to propose generation g >= 1: all ConvergenceFactor(g)
  // unless an algorithm gives each leader its own.
  virtual std::array<double, 3> LeaderConvergenceFactors(int g) const;
  // mu_Omega = (Dist_max - Dist_mean) / Dist_max of each leader over the current population
  // (eqs. 23-25); zeros before the first Tell.
  std::array<double, 3> LeaderMu() const;

 protected:
  Gwo(const char* name, const OptimizerOptions& options, Vector lower, Vector upper)
      : Algorithm(name, options, std::move(lower), std::move(upper)) {}
  // The weights of the three leaders' pulls, or none for eq. 16's plain average.
  virtual std::optional<std::array<double, 3>> LeaderWeights() const { return std::nullopt; }

  void Propose() override;
  void Absorb(const std::vector<Evaluation>& evals) override;
  Shape StateShape(const OptimizerState& s, bool proposed) const override;
};

}  // namespace optim
