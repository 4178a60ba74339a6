// What a run of any algorithm is configured with: the common part (algorithm, population,
// generations, seed), each algorithm's own section, and the two rules every algorithm shares (the
// search-box contraction and the epsilon level of the constraint handling). The defaults are
// Table 6's; each section's Validate() names the offending field and value.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace optim {

// DGWOA (spec §9). The convergence factor a: kLog is eq. 22 with its undefined mu read as the
// constant kappa; kLinear is GWO's eq. 21; kLogLeaderMu is eq. 22 with mu read as each leader's own
// mu_Omega of eq. 25, giving one a per leader. Weights: adaptive (eq. 26) or fixed.
struct DgwoaOptions {
  enum class Schedule { kLog, kLinear, kLogLeaderMu } schedule = Schedule::kLog;
  enum class Weights { kAdaptive, kFixed } weights = Weights::kAdaptive;
  double kappa = 1.718281828459045;                // e - 1: a runs from 2 to exactly 0
  std::array<double, 3> fixed_weights{0.5, 0.4, 0.1};  // Table 6
  void Validate() const;
};

// PSO (Table 6). The velocity limit is either Table 6's absolute +-v_max in every dimension or,
// per dimension, +-v_max_fraction times the width of the original bounds (pagmo's
// vwidth = (ub - lb) * max_vel).
struct PsoOptions {
  double w_start = 0.9, w_end = 0.1, c1 = 2.0, c2 = 2.0, v_max = 6.0;
  enum class VelocityLimit { kAbsolute, kRangeFraction } velocity_limit = VelocityLimit::kAbsolute;
  double v_max_fraction = 0.5;
  void Validate() const;
};

// CMA-ES (optim/cmaes.h): the initial step size, as a fraction of every dimension's width (the
// search runs in the box's normalised coordinates). Lambda is optimizer.population; Hansen's
// default for n free parameters is 4 + floor(3 ln n) (14 for 32, 16 for 72).
struct CmaesOptions {
  double sigma0 = 0.3;
  void Validate() const;
};

// Search-box contraction (spec §9), shared by every algorithm (optim/box.h).
//   kLiteral: the paper's rule as first implemented: after any generation in which more than half
//     the batch is infeasible (failed evaluations included), contract around alpha; never expand.
//   kGuarded: the initial uniform batch, the batches of the first `warmup` of the run (as a
//     fraction of the updates) and failed evaluations are not counted, the box contracts only
//     around a feasible alpha, it grows again by 1/factor after a generation whose infeasible
//     fraction is at most expand_below, and a dimension in which alpha sits on a contracted edge
//     is re-centred on alpha at the width it had before.
//   kOff: the box stays the original bounds.
struct ContractionOptions {
  enum class Rule { kLiteral, kGuarded, kOff } rule = Rule::kGuarded;
  double factor = 0.8;
  double min_fraction = 0.01;
  double expand_below = 0.25;
  // 0.4: about where the log schedule's a falls to 1 (0.378); GWO's linear one reaches it at 0.5.
  double warmup = 0.4;
  void Validate() const;
};

// Constraint handling (optim/ranking.h). The feasibility rules of spec §9 rank any feasible
// candidate above any infeasible one. With start > 0 the rules use an epsilon level instead
// (Takahama and Sakai's epsilon-constrained method): a candidate whose violation is at most
// epsilon counts as feasible and is ranked by f, so that early generations may cross slightly
// infeasible regions (an overshoot a little above its limit) towards better f. Epsilon falls from
// start as (1 - progress / until)^2 and is 0 from progress `until` on, so the run ends under the
// plain rules. A divergence's violation is at least 1: only a level above 1 would admit one. 0 (the
// default) keeps the plain rules, bit for bit.
struct EpsilonOptions {
  double start = 0;
  double until = 0.5;
  void Validate() const;
};

struct OptimizerOptions {
  std::string algorithm = "dgwoa";  // a name in optim/registry.h
  int population = 50;
  int generations = 200;  // evaluated batches, the initial one included (50 x 200 = 10,000)
  std::uint64_t seed = 1;
  // A warm start (docs/optimizers.md, "Warm start"): the free vector to start from, or empty for
  // the uniform initial population. Generation 0 is then this point and, for every other member,
  // the point moved by up to start_spread of each dimension's width, uniformly and independently,
  // clamped into the bounds; CMA-ES's mean starts at it.
  std::vector<double> start;
  double start_spread = 0.1;
  DgwoaOptions dgwoa;
  PsoOptions pso;
  CmaesOptions cmaes;
  ContractionOptions contraction;
  EpsilonOptions epsilon;

  // Every section, and the population against the algorithm's minimum. Throws
  // std::invalid_argument naming the offending value.
  void Validate() const;
};

const char* ScheduleName(DgwoaOptions::Schedule s);
const char* ContractionName(ContractionOptions::Rule r);
const char* VelocityLimitName(PsoOptions::VelocityLimit v);

// The shortest of %.15g and %.17g that reads back as v (0.7, not 0.69999999999999996), for
// messages that quote a value.
std::string Num(double v);

}  // namespace optim
