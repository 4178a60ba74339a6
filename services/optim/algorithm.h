// The interface every optimiser implements (pagmo2's user-defined algorithm, in ask/tell form):
// Ask proposes a whole generation, Tell absorbs its evaluations by index, Save and Restore carry
// a run across a restart bit for bit.
//
// A generation is proposed whole, evaluated whole by whoever holds the evaluator, and only then
// absorbed. The paper's pseudo-code updates the leaders wolf by wolf; the batch form is the one
// that can be distributed, and it is what this library implements. Generation 0 is the initial
// population, uniform in the bounds (or spread around a warm start) and the same for every
// algorithm for a seed.
//
// The public methods are not virtual: the checks and the bookkeeping every algorithm shares (the
// generation count, the batch statistics, the box contraction of optim/box.h, the shape checks of
// a restored state) live here once, and an algorithm supplies only its own steps. All randomness
// comes from one MT19937-64 engine seeded by the options and drawn in a fixed order during Ask, so
// a run depends only on its seed and its evaluations, never on who evaluated what or when.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "optim/box.h"
#include "optim/options.h"
#include "optim/problem.h"
#include "optim/random.h"

namespace optim {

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
  // What else an algorithm keeps, by name (CMA-ES: its mean, step size, paths and covariance).
  std::map<std::string, Vector> arrays;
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

class Algorithm {
 public:
  virtual ~Algorithm() = default;
  Algorithm(const Algorithm&) = delete;
  Algorithm& operator=(const Algorithm&) = delete;

  // The current generation's candidates; calling it again before Tell returns the same batch.
  const std::vector<Vector>& Ask();
  // The evaluations of the batch Ask returned, by index.
  GenerationStats Tell(const std::vector<Evaluation>& evals);
  OptimizerState Save() const;
  // Throws std::invalid_argument when the state does not fit these options and bounds.
  void Restore(const OptimizerState& state);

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

 protected:
  // Validates the options (for the algorithm `name`, which they must name) and the bounds;
  // throws std::invalid_argument naming the value.
  Algorithm(const char* name, const OptimizerOptions& options, Vector lower, Vector upper);

  // After the uniform initial batch is drawn (PSO: its zero velocities).
  virtual void StartPopulation() {}
  // Generation state_.generation >= 1: rewrite state_.positions inside state_.box.
  virtual void Propose() = 0;
  // state_.generation has been advanced past the batch `evals` scores: update the leaders (alpha
  // first) and whatever else the algorithm keeps.
  virtual void Absorb(const std::vector<Evaluation>& evals) = 0;
  // The sizes of what the algorithm keeps beside the batch, for Restore's shape checks; -1: any.
  struct Shape {
    long velocities = -1, pbest = 0, leaders = 0;
  };
  virtual Shape StateShape(const OptimizerState& s, bool proposed) const = 0;
  // The algorithm's own part of the state (OptimizerState::arrays): written by Save; checked and
  // taken by Restore after the common checks passed (throwing std::invalid_argument, with nothing
  // changed, when it does not fit).
  virtual void SaveOwn(OptimizerState&) const {}
  virtual void RestoreOwn(const OptimizerState& s);

  double Uniform();
  // 0 for the first update, 1 for the last: generation g >= 1 is produced by update T = g - 1 of
  // T_max = generations - 2 updates, so the schedules reach their end value at the last generation.
  double Progress(int g) const;
  // The feasibility rules at the epsilon level of the generation being told (optim/ranking.h).
  bool BetterNow(const Evaluation& a, const Evaluation& b) const;

  OptimizerOptions options_;
  Vector lower_, upper_;
  Box bounds_;
  OptimizerState state_;

 private:
  Mt19937_64 rng_;
};

}  // namespace optim
