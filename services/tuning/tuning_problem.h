// The controller-tuning problem: a free parameter vector of a tuning space, scored on one or more
// scenarios (robust tuning), with the constraints of spec §9. This is the problem that both the
// in-process runner and the distributed coordinator optimise; the coordinator sends the
// simulations to workers and combines their metrics with CombineMetrics, the same function the
// in-process problem uses, so both give identical evaluations.
#pragma once

#include <cmath>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "optim/optimizer.h"
#include "optim/problem.h"
#include "optim/run.h"
#include "quadsim/evaluate.h"
#include "tuning/objective.h"
#include "tuning/uncertainty.h"

namespace tuning {

enum class Aggregate {
  kWeightedSum,  // sum of w_s f_s (spec §5)
  kMax,          // the worst scenario
  kWorstMean,    // the mean of the worst k scenarios (k = TuningJob::worst_k)
};

// Everything a tuning job fixes, after defaults and validation (see jobspec::ToTuningJob).
struct TuningJob {
  std::string name;
  std::vector<quadsim::Scenario> scenarios;
  std::vector<double> scenario_weights;
  Aggregate aggregate = Aggregate::kWeightedSum;
  int worst_k = 1;  // for Aggregate::kWorstMean
  // Scenarios drawn from one scenario's uncertainty (tuning/uncertainty.h) are a group: the draws'
  // f combine by the group's rule into one score, and `aggregate` combines the groups and the
  // other scenarios. Empty when no scenario has uncertainty (then every scenario stands alone).
  std::vector<DrawGroup> groups;
  ObjectiveSpec objective;
  // Scenarios the tuned controller is reported on but not tuned for (robustness held out).
  std::vector<quadsim::Scenario> holdout;
  quadsim::TuningSpace space = quadsim::TuningSpace::Preset("nlpid-gains");
  bool require_certificate = false;
  optim::OptimizerOptions optimizer;
  optim::Termination termination;
  int batch_size = 0;  // candidates per worker request; 0 = chosen from the worker's capacity
  // Benchmark only (scaling benchmarks of the service): when set, EvaluateBatch simulates nothing.
  // It waits this many milliseconds per candidate, one candidate after the other as a simulation
  // would take them, and scores each by BenchSphere. Scenarios, objective and certificate do not
  // score then.
  std::optional<double> bench_sleep_ms;
};

// Upper bound of TuningJob::bench_sleep_ms: a request of a few candidates stays well inside the
// coordinator's request timeout.
constexpr double kMaxBenchSleepMs = 1000;

// The benchmark kind's score: the sphere function of the free vector scaled to the box,
// f = sum_i (2 (x_i - m_i) / (u_i - l_i))^2 with m the box's centre (0 at the centre, 1 per
// dimension at a face), always feasible. Deterministic: a fixed order of summation.
optim::Evaluation BenchSphere(const optim::Vector& x, const optim::Vector& lower, const optim::Vector& upper);

// f and violation of one candidate from its per-scenario metrics (spec §9): infeasible when a
// simulation diverged (violation: the lost fraction of the horizon), when the certificate is
// required and fails (violation: how far the gains are from it), or beyond a limit of the
// objective (violation: the normalised excess; see ObjectiveSpec).
optim::Evaluation CombineMetrics(const TuningJob& job, const quadsim::Params& params,
                                 const std::vector<quadsim::Metrics>& per_scenario);

// The violation of the objective's limits alone, and the hover stability figures it used (the
// worst over the job's scenarios' plants).
struct QualityCheck {
  double violation = 0;
  double spectral_abscissa = 0;
  double min_damping_ratio = 1;
  // The worst margins over every loop of every plant (when the objective limits any of them).
  double gain_margin_db = INFINITY, phase_margin_deg = INFINITY, delay_margin_ms = INFINITY;
  double disk_margin = INFINITY, sensitivity_peak = 0;
};

// The frequencies on which the objective's margin limits are checked (MarginOptions::grid_points).
constexpr int kObjectiveMarginGrid = 400;
QualityCheck CheckQuality(const TuningJob& job, const quadsim::Params& params,
                          const std::vector<quadsim::Metrics>& per_scenario);

class TuningProblem : public optim::Problem {
 public:
  explicit TuningProblem(TuningJob job);
  std::string Name() const override { return job_.name; }
  int Dim() const override { return job_.space.NumFree(); }
  optim::Vector Lower() const override { return job_.space.FreeLower(); }
  optim::Vector Upper() const override { return job_.space.FreeUpper(); }
  optim::Evaluation Evaluate(const optim::Vector& x) const override;
  std::vector<optim::Evaluation> EvaluateBatch(const std::vector<optim::Vector>& xs) const override;

  const TuningJob& job() const { return job_; }
  const std::vector<std::shared_ptr<const quadsim::PreparedScenario>>& prepared() const { return prepared_; }

 private:
  TuningJob job_;
  std::vector<std::shared_ptr<const quadsim::PreparedScenario>> prepared_;
};

}  // namespace tuning
