// The controller-tuning problem: a free parameter vector of a tuning space, scored on one or more
// scenarios (robust tuning), with the constraints of spec §9. This is the problem that both the
// in-process runner and the distributed coordinator optimise; the coordinator sends the
// simulations to workers and combines their metrics with CombineMetrics, the same function the
// in-process problem uses, so both give identical evaluations.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "optim/optimizer.h"
#include "optim/problem.h"
#include "optim/run.h"
#include "quadsim/evaluate.h"

namespace tuning {

enum class Aggregate { kWeightedSum, kMax };

// Everything a tuning job fixes, after defaults and validation (see jobspec::ToTuningJob).
struct TuningJob {
  std::string name;
  std::vector<quadsim::Scenario> scenarios;
  std::vector<double> scenario_weights;
  Aggregate aggregate = Aggregate::kWeightedSum;
  quadsim::TuningSpace space = quadsim::TuningSpace::Preset("nlpid-gains");
  bool require_certificate = false;
  optim::OptimizerOptions optimizer;
  optim::Termination termination;
  int batch_size = 0;  // candidates per worker request; 0 = chosen from the worker's capacity
};

// f and violation of one candidate from its per-scenario metrics (spec §9): infeasible when a
// simulation diverged (violation: the lost fraction of the horizon) or when the certificate is
// required and fails (violation: how far the gains are from it).
optim::Evaluation CombineMetrics(const TuningJob& job, const quadsim::Params& params,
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
