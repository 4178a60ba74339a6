// CMA-ES (Hansen, "The CMA Evolution Strategy: A Tutorial", 2016; (mu/mu_w, lambda) with
// cumulative step-size adaptation, rank-one and rank-mu covariance updates, the tutorial's default
// constants), generational like the others: Ask samples lambda = optimizer.population candidates
// from N(m, sigma^2 C), Tell ranks them and updates the distribution.
//
// Readings (docs/optimizers.md, "CMA-ES"):
// - It works in coordinates normalised by the original bounds, u = (x - lower) / (upper - lower),
//   so that one sigma fits dimensions of any width (the contracted box in force only clamps); it
//   starts at the bounds' centre, or at a warm start, with sigma0 (CmaesOptions, default 0.3) and
//   C = I.
// - Generation 0 is the uniform batch every algorithm starts from; the distribution learns from it
//   as from any other batch (its mean moves to the recombined best half).
// - Bounds: a sample outside the search box is repaired onto it (clamped) and the update uses the
//   repaired point, so the distribution learns where the box is (the tutorial's repair, without its
//   penalty term: the box is the user's stated range of each gain).
// - Ranking: the feasibility rules with the epsilon level (optim/ranking.h), stable in batch order.
// - The best so far is kept as the one leader, as PSO's global best.
// - The eigendecomposition of C (Eigen's SelfAdjointEigenSolver) is made after every update; the
//   state keeps m, sigma, both evolution paths and C, and a restored run decomposes C again, which
//   gives the same B and D bit for bit.
#pragma once

#include <Eigen/Dense>

#include "optim/algorithm.h"

namespace optim {

class Cmaes : public Algorithm {
 public:
  Cmaes(const OptimizerOptions& options, Vector lower, Vector upper);

  // The strategy's constants for this dimension and lambda (the tutorial's defaults).
  struct Constants {
    int mu = 0;
    Eigen::VectorXd weights;  // positive, summing to 1
    double mu_eff = 0, c_sigma = 0, d_sigma = 0, c_c = 0, c_1 = 0, c_mu = 0, chi_n = 0;
  };
  const Constants& constants() const { return k_; }
  double sigma() const { return sigma_; }
  const Eigen::VectorXd& mean() const { return mean_; }  // normalised coordinates
  const Eigen::MatrixXd& covariance() const { return c_; }

 protected:
  void Propose() override;
  void Absorb(const std::vector<Evaluation>& evals) override;
  Shape StateShape(const OptimizerState& s, bool proposed) const override;
  void SaveOwn(OptimizerState& s) const override;
  void RestoreOwn(const OptimizerState& s) override;

 private:
  // A standard normal deviate from two of the run's uniform draws (Box-Muller, the cosine only, so
  // that no deviate is held over between calls).
  double Normal();
  void Decompose();  // B and D from C

  Constants k_;
  Eigen::VectorXd mean_, p_sigma_, p_c_;
  double sigma_ = 0;
  Eigen::MatrixXd c_, b_;
  Eigen::VectorXd d_;  // square roots of C's eigenvalues
};

}  // namespace optim
