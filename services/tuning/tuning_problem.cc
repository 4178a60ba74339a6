#include "tuning/tuning_problem.h"

#include <algorithm>
#include <stdexcept>

namespace tuning {

optim::Evaluation CombineMetrics(const TuningJob& job, const quadsim::Params& params,
                                 const std::vector<quadsim::Metrics>& per_scenario) {
  optim::Evaluation e;
  double f = 0, violation = 0;
  for (size_t s = 0; s < per_scenario.size(); ++s) {
    const quadsim::Metrics& m = per_scenario[s];
    const double w = job.scenario_weights.empty() ? 1.0 : job.scenario_weights[s];
    if (job.aggregate == Aggregate::kMax) {
      f = s == 0 ? m.f : std::max(f, m.f);
    } else {
      f += w * m.f;
    }
    if (m.status == quadsim::SimStatus::kDiverged) {
      const double t_f = job.scenarios[s].t_final_s;
      violation += (t_f - m.t_end_s) / t_f + 1e-9;  // strictly positive even at the last step
    }
  }
  if (job.require_certificate) violation += quadsim::CertificateViolation(quadsim::Certify(params));
  e.f = f;
  e.violation = violation;
  e.status = violation > 0 ? optim::EvalStatus::kInfeasible : optim::EvalStatus::kOk;
  return e;
}

TuningProblem::TuningProblem(TuningJob job) : job_(std::move(job)) {
  if (job_.scenarios.empty()) throw std::invalid_argument("job has no scenario");
  job_.space.Validate();
  for (const auto& s : job_.scenarios) prepared_.push_back(quadsim::Prepare(s));
}

optim::Evaluation TuningProblem::Evaluate(const optim::Vector& x) const { return EvaluateBatch({x}).front(); }

std::vector<optim::Evaluation> TuningProblem::EvaluateBatch(const std::vector<optim::Vector>& xs) const {
  std::vector<quadsim::Params> params;
  params.reserve(xs.size());
  for (const auto& x : xs) params.push_back(job_.space.Expand(x));
  std::vector<std::vector<quadsim::Metrics>> per_candidate(xs.size());
  for (const auto& ps : prepared_) {
    const std::vector<quadsim::Metrics> m = quadsim::EvaluateBatch(*ps, params);
    for (size_t i = 0; i < xs.size(); ++i) per_candidate[i].push_back(m[i]);
  }
  std::vector<optim::Evaluation> out;
  out.reserve(xs.size());
  for (size_t i = 0; i < xs.size(); ++i) out.push_back(CombineMetrics(job_, params[i], per_candidate[i]));
  return out;
}

}  // namespace tuning
