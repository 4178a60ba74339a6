// Particle swarm optimisation as the paper compares it (eqs. 12-13, Table 6): each particle's
// velocity follows its own best and the swarm's, with an inertia weight falling linearly from
// w_start to w_end and a velocity limit (PsoOptions in optim/options.h).
#pragma once

#include "optim/algorithm.h"

namespace optim {

class Pso : public Algorithm {
 public:
  Pso(const OptimizerOptions& options, Vector lower, Vector upper)
      : Algorithm("pso", options, std::move(lower), std::move(upper)) {}

  // The velocity limit of dimension d.
  double VelocityLimit(int d) const;
  // The inertia weight used to propose generation g >= 1.
  double InertiaWeight(int g) const;

 protected:
  void StartPopulation() override;
  void Propose() override;
  void Absorb(const std::vector<Evaluation>& evals) override;
  Shape StateShape(const OptimizerState& s, bool proposed) const override;
};

}  // namespace optim
