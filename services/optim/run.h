// Driving an optimiser to termination with a batch evaluator, and the termination rules of
// spec §9 (generations, evaluation budget, target f, stall, wall clock, cancellation).
#pragma once

#include <atomic>
#include <chrono>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "optim/optimizer.h"

namespace optim {

struct Termination {
  std::optional<std::uint64_t> max_evaluations;  // a generation is not started if it would exceed it
  std::optional<double> target_f;                // stop once a feasible best reaches it
  int stall_generations = 0;                     // 0: off
  double wall_clock_s = 0;                       // 0: off
  const std::atomic<bool>* cancel = nullptr;

  void Validate() const;  // throws std::invalid_argument (a zero budget, a NaN target, ...)
};

enum class StopReason {
  kNone = 0,
  kGenerations,
  kEvaluations,
  kTarget,
  kStall,
  kWallClock,
  kCancelled,
  kObserver,
};
const char* StopReasonName(StopReason r);

// Checked before every generation. Returns kNone to go on.
StopReason CheckTermination(const Optimizer& opt, const Termination& term, double elapsed_s);

struct GenerationReport {
  GenerationStats stats;
  Vector best_x;
  Box box;
  double elapsed_s = 0;
};

// Returning false stops the run (reason kObserver).
using Observer = std::function<bool(const GenerationReport&)>;

struct RunResult {
  StopReason reason = StopReason::kNone;
  bool has_best = false;
  Member best;
  std::vector<GenerationReport> history;
  std::uint64_t evaluations = 0;
  int generations = 0;
  double elapsed_s = 0;
};

// Run's loop turned inside out, for an evaluator that answers later (the service's workers): the
// owner asks for a generation, has it scored however it likes and in any order, and tells the
// scores back by candidate index. The termination rules and each generation's report are Run's
// own, so a distributed run stops where, and records what, the in-process run does.
class Driver {
 public:
  // Validates `term` (std::invalid_argument). `opt` must outlive the driver.
  Driver(Optimizer& opt, const Termination& term);
  // Before a generation, at `elapsed_s` into the run: kNone and a batch to score (batch()), or
  // why the run ends.
  StopReason Next(double elapsed_s);
  bool open() const { return batch_ != nullptr; }
  const std::vector<Vector>& batch() const;
  // The open generation's scores, one per candidate in batch order: the optimiser is told them,
  // and the generation's report comes back.
  GenerationReport Tell(const std::vector<Evaluation>& evals, double elapsed_s);

 private:
  Optimizer& opt_;
  Termination term_;
  const std::vector<Vector>* batch_ = nullptr;
};

RunResult Run(Optimizer& opt, BatchEvaluator& evaluator, const Termination& term,
              const Observer& observer = nullptr);

}  // namespace optim
