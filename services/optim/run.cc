#include "optim/run.h"

#include <cmath>
#include <stdexcept>

#include "common/check.h"

namespace optim {

void Termination::Validate() const {
  if (max_evaluations && *max_evaluations == 0) {
    throw std::invalid_argument("termination.max_evaluations must be positive, got 0");
  }
  if (target_f && std::isnan(*target_f)) throw std::invalid_argument("termination.target_f is NaN");
  if (stall_generations < 0) {
    throw std::invalid_argument("termination.stall_generations must be >= 0, got " +
                                std::to_string(stall_generations));
  }
  if (!(wall_clock_s >= 0) || std::isinf(wall_clock_s)) {
    throw std::invalid_argument("termination.wall_clock_s must be >= 0, got " + std::to_string(wall_clock_s));
  }
}

const char* StopReasonName(StopReason r) {
  switch (r) {
    case StopReason::kNone:
      return "running";
    case StopReason::kGenerations:
      return "generations";
    case StopReason::kEvaluations:
      return "evaluation budget";
    case StopReason::kTarget:
      return "target reached";
    case StopReason::kStall:
      return "stalled";
    case StopReason::kWallClock:
      return "wall clock";
    case StopReason::kCancelled:
      return "cancelled";
    case StopReason::kObserver:
      return "stopped by observer";
  }
  return "?";
}

StopReason CheckTermination(const Optimizer& opt, const Termination& term, double elapsed_s) {
  if (term.cancel != nullptr && term.cancel->load()) return StopReason::kCancelled;
  if (opt.Finished()) return StopReason::kGenerations;
  const Member* best = opt.Best();
  if (term.target_f && best != nullptr && best->eval.Feasible() && best->eval.f <= *term.target_f) {
    return StopReason::kTarget;
  }
  if (term.max_evaluations &&
      opt.evaluations() + static_cast<std::uint64_t>(opt.options().population) > *term.max_evaluations) {
    return StopReason::kEvaluations;
  }
  if (term.stall_generations > 0 && best != nullptr &&
      opt.generation() - opt.last_improvement_generation() >= term.stall_generations) {
    return StopReason::kStall;
  }
  if (term.wall_clock_s > 0 && elapsed_s >= term.wall_clock_s) return StopReason::kWallClock;
  return StopReason::kNone;
}

Driver::Driver(Optimizer& opt, const Termination& term) : opt_(opt), term_(term) { term_.Validate(); }

StopReason Driver::Next(double elapsed_s) {
  TUNER_CHECK(batch_ == nullptr, "a generation is asked for only after the last one was told");
  const StopReason reason = CheckTermination(opt_, term_, elapsed_s);
  if (reason == StopReason::kNone) batch_ = &opt_.Ask();
  return reason;
}

const std::vector<Vector>& Driver::batch() const {
  TUNER_CHECK(batch_ != nullptr, "a batch is read only while its generation is open");
  return *batch_;
}

GenerationReport Driver::Tell(const std::vector<Evaluation>& evals, double elapsed_s) {
  TUNER_CHECK(batch_ != nullptr && evals.size() == batch_->size(),
              "a generation is told one score per candidate of its batch");
  batch_ = nullptr;
  GenerationReport rep;
  rep.stats = opt_.Tell(evals);
  rep.best_x = opt_.Best()->x;
  rep.box = opt_.box();
  rep.elapsed_s = elapsed_s;
  return rep;
}

RunResult Run(Optimizer& opt, BatchEvaluator& evaluator, const Termination& term, const Observer& observer) {
  Driver driver(opt, term);
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  RunResult result;
  const int start_generation = opt.generation();
  const std::uint64_t start_evals = opt.evaluations();
  for (;;) {
    result.reason = driver.Next(elapsed());
    if (result.reason != StopReason::kNone) break;
    const std::vector<Evaluation> evals = evaluator.Evaluate(driver.batch());
    result.history.push_back(driver.Tell(evals, elapsed()));
    if (observer && !observer(result.history.back())) {
      result.reason = StopReason::kObserver;
      break;
    }
  }
  if (const Member* best = opt.Best()) {
    result.has_best = true;
    result.best = *best;
  }
  result.generations = opt.generation() - start_generation;
  result.evaluations = opt.evaluations() - start_evals;
  result.elapsed_s = elapsed();
  return result;
}

}  // namespace optim
