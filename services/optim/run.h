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

RunResult Run(Optimizer& opt, BatchEvaluator& evaluator, const Termination& term,
              const Observer& observer = nullptr);

}  // namespace optim
