// Generational GWO (eqs. 14-21), DGWOA (eqs. 22-26) and PSO (eqs. 12-13) with the defaults of
// Table 6 and the constraint handling of spec §9, behind one ask/tell interface.
//
// A generation is proposed whole (Ask), evaluated whole by whoever holds the evaluator, and only
// then absorbed (Tell). The paper's pseudo-code updates the leaders wolf by wolf; the batch form is
// the one that can be distributed, and it is what this library implements. Generation 0 is the
// initial population, uniform in the bounds and the same for all three algorithms for a seed;
// `generations` counts every evaluated batch including it (50 x 200 = 10,000 evaluations).
//
// All randomness comes from one MT19937-64 engine (optim/random.h) seeded by the options and drawn in a fixed order
// during Ask, so a run depends only on its seed and its evaluations, never on who evaluated what
// or when. Save() captures everything; a restored optimiser continues bit-identically.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "optim/problem.h"
#include "optim/random.h"

namespace optim {

enum class Algorithm { kGwo, kDgwoa, kPso };
const char* AlgorithmName(Algorithm a);
Algorithm ParseAlgorithm(const std::string& name);  // throws std::invalid_argument

struct OptimizerOptions {
  Algorithm algorithm = Algorithm::kDgwoa;
  int population = 50;
  int generations = 200;
  std::uint64_t seed = 1;
  // DGWOA (spec §9). The convergence factor a: kLog is eq. 22 with its undefined mu read as the
  // constant kappa; kLinear is GWO's eq. 21; kLogLeaderMu is eq. 22 with mu read as each leader's
  // own mu_Omega of eq. 25, giving one a per leader. Weights: adaptive (eq. 26) or fixed.
  enum class Schedule { kLog, kLinear, kLogLeaderMu } dgwoa_schedule = Schedule::kLog;
  enum class Weights { kAdaptive, kFixed } dgwoa_weights = Weights::kAdaptive;
  double dgwoa_kappa = 1.718281828459045;  // e - 1: a runs from 2 to exactly 0
  std::array<double, 3> dgwoa_fixed_weights{0.5, 0.4, 0.1};  // Table 6
  // PSO (Table 6). The velocity limit is either Table 6's absolute +-pso_v_max in every dimension
  // or, per dimension, +-pso_v_max_fraction times the width of the original bounds (pagmo's
  // vwidth = (ub - lb) * max_vel).
  double pso_w_start = 0.9, pso_w_end = 0.1, pso_c1 = 2.0, pso_c2 = 2.0, pso_v_max = 6.0;
  enum class VelocityLimit { kAbsolute, kRangeFraction } pso_velocity_limit = VelocityLimit::kAbsolute;
  double pso_v_max_fraction = 0.5;
  // Search-box contraction (spec §9).
  //   kLiteral: the paper's rule as first implemented: after any generation in which more than half
  //     the batch is infeasible (failed evaluations included), contract around alpha; never expand.
  //   kGuarded: the initial uniform batch, the batches of the first contraction_warmup of the run
  //     (as a fraction of the updates) and failed evaluations are not counted, the box contracts
  //     only around a feasible alpha, it grows again by 1/contraction_factor after a generation
  //     whose infeasible fraction is at most contraction_expand_below, and a dimension in which
  //     alpha sits on a contracted edge is re-centred on alpha at the width it had before.
  //   kOff: the box stays the original bounds.
  enum class Contraction { kLiteral, kGuarded, kOff } contraction = Contraction::kGuarded;
  double contraction_factor = 0.8;
  double contraction_min_fraction = 0.01;
  double contraction_expand_below = 0.25;
  // 0.4: about where the log schedule's a falls to 1 (0.378); GWO's linear one reaches it at 0.5.
  double contraction_warmup = 0.4;
  // Constraint handling. The feasibility rules of spec §9 (`Better`) rank any feasible candidate
  // above any infeasible one. With epsilon_start > 0 the rules use an epsilon level instead
  // (Takahama and Sakai's epsilon-constrained method): a candidate whose violation is at most
  // epsilon counts as feasible and is ranked by f, so that early generations may cross slightly
  // infeasible regions (an overshoot a little above its limit) towards better f. Epsilon falls
  // from epsilon_start as (1 - progress / epsilon_until)^2 and is 0 from progress epsilon_until
  // on, so the run ends under the plain rules. A divergence's violation is at least 1: only a
  // level above 1 would admit one. 0 (the default) keeps the plain rules, bit for bit.
  double epsilon_start = 0;
  double epsilon_until = 0.5;

  // Throws std::invalid_argument naming the offending value.
  void Validate() const;
};

const char* ScheduleName(OptimizerOptions::Schedule s);
const char* ContractionName(OptimizerOptions::Contraction c);
const char* VelocityLimitName(OptimizerOptions::VelocityLimit v);

struct Box {
  Vector lower, upper;
};

struct Member {
  Vector x;
  Evaluation eval;
};

// Everything needed to continue a run (mirrored by tuner.v1.OptimizerState for storage).
struct OptimizerState {
  int generation = 0;  // batches evaluated
  std::uint64_t evaluations = 0;
  std::string rng;
  std::vector<Vector> positions;   // the last proposed batch
  std::vector<Vector> velocities;  // PSO
  std::vector<Member> pbest;       // PSO
  std::vector<Member> leaders;     // alpha, beta, delta (PSO: the global best)
  Box box;
  int last_improvement_generation = 0;
  bool awaiting_results = false;   // Ask() was called and Tell() is pending
};

struct GenerationStats {
  int generation = 0;  // 1-based count of evaluated batches
  double best_f = 0;   // best (by the feasibility rules) found so far
  bool best_feasible = false;
  double mean_f = 0, std_f = 0;  // over this batch's finite objective values
  int infeasible = 0;
  std::uint64_t evaluations = 0;
  bool box_contracted = false;
  bool box_expanded = false;  // kGuarded: the box grew (or re-centred a dimension) after this batch
};

class Optimizer {
 public:
  // Throws std::invalid_argument for invalid options or bounds (naming the value).
  Optimizer(const OptimizerOptions& options, Vector lower, Vector upper);

  // The current generation's candidates; calling it again before Tell returns the same batch.
  const std::vector<Vector>& Ask();
  // The evaluations of the batch Ask returned, by index.
  GenerationStats Tell(const std::vector<Evaluation>& evals);

  bool Finished() const { return state_.generation >= options_.generations; }
  int generation() const { return state_.generation; }
  std::uint64_t evaluations() const { return state_.evaluations; }
  int dim() const { return static_cast<int>(lower_.size()); }
  const OptimizerOptions& options() const { return options_; }
  const Box& box() const { return state_.box; }
  const Box& bounds() const { return bounds_; }
  // The best candidate so far (leader alpha). Empty before the first Tell.
  const Member* Best() const { return state_.leaders.empty() ? nullptr : &state_.leaders.front(); }
  int last_improvement_generation() const { return state_.last_improvement_generation; }

  // The convergence factor a (GWO: eq. 21, DGWOA: eq. 22) used to propose generation g >= 1.
  // With Schedule::kLogLeaderMu it is the value for mu = kappa; LeaderConvergenceFactors gives the
  // three that are used.
  double ConvergenceFactor(int g) const;
  // The factors a_alpha, a_beta, a_delta used to propose generation g >= 1 from the current
  // population and leaders: all equal to ConvergenceFactor(g) except with kLogLeaderMu, where
  // a_Omega = 2 (1 - ln(1 + mu_Omega T/T_max)) with mu_Omega of eq. 25.
  std::array<double, 3> LeaderConvergenceFactors(int g) const;
  // mu_Omega = (Dist_max - Dist_mean) / Dist_max of each leader over the current population
  // (eqs. 23-25); zeros before the first Tell.
  std::array<double, 3> LeaderMu() const;
  // The DGWOA weights (eqs. 23-26) for the current population and leaders.
  std::array<double, 3> DgwoaWeights() const;
  // The PSO velocity limit of dimension d.
  double VelocityLimit(int d) const;
  // The PSO inertia weight used to propose generation g >= 1.
  double InertiaWeight(int g) const;

  OptimizerState Save() const;
  // Throws std::invalid_argument when the state does not fit these options and bounds.
  void Restore(const OptimizerState& state);

 private:
  void ProposeInitial();
  void ProposeWolves();
  void ProposeParticles();
  void UpdateLeaders(const std::vector<Evaluation>& evals);
  // The feasibility rules at the epsilon level of the generation being told (Better when 0).
  double Epsilon() const;
  bool BetterNow(const Evaluation& a, const Evaluation& b) const;
  void ContractBox();
  // kGuarded: decides contraction or expansion after a batch; returns {contracted, expanded}.
  std::pair<bool, bool> GuardedBoxUpdate(const std::vector<Evaluation>& evals);
  void ResizeBox(double scale);
  void PlaceInterval(int d, double centre, double width);
  double Uniform();
  double Progress(int g) const;  // 0 for the first update, 1 for the last

  OptimizerOptions options_;
  Vector lower_, upper_;
  Box bounds_;
  Mt19937_64 rng_;
  OptimizerState state_;
};

}  // namespace optim
