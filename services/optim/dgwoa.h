// The Diversified Grey Wolf Optimizer (the paper's eqs. 22-26): GWO with a logarithmic
// convergence factor (eq. 22) and leader weights adapted to each leader's distance from the pack
// (eqs. 23-26), with the readings of spec §9 as DgwoaOptions in optim/options.h.
#pragma once

#include "optim/gwo.h"

namespace optim {

class Dgwoa : public Gwo {
 public:
  Dgwoa(const OptimizerOptions& options, Vector lower, Vector upper)
      : Gwo("dgwoa", options, std::move(lower), std::move(upper)) {}

  // eq. 22 with mu read as kappa (schedule kLog); eq. 21 otherwise.
  double ConvergenceFactor(int g) const override;
  // With kLogLeaderMu, a_Omega = 2 (1 - ln(1 + mu_Omega T/T_max)) with mu_Omega of eq. 25.
  std::array<double, 3> LeaderConvergenceFactors(int g) const override;
  // The weights of eq. 26 for the current population and leaders (Table 6's fixed ones before
  // the first Tell, for a collapsed population, or with Weights::kFixed).
  std::array<double, 3> DgwoaWeights() const;

 protected:
  std::optional<std::array<double, 3>> LeaderWeights() const override { return DgwoaWeights(); }
};

}  // namespace optim
