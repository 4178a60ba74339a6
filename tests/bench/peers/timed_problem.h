// The project's tuning problem with a clock around every call into the simulation, so that a
// benchmark can split a run's wall time into simulation and everything else (optimiser, evaluator,
// messaging). Used only by the peer-comparison bench (run.sh beside this file).
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "jobspec/jobspec.h"
#include "optim/problem.h"
#include "tuning/tuning_problem.h"

namespace peers {

// Peers without constraint handling (pagmo's PSO and GWO, Optuna's TPE) minimise one number: f plus
// this weight times the project's violation (spec §9). A candidate that completes its flights with a
// quality violation v in (0, 1) then scores above every feasible f seen on these cases (f < 1e4),
// and a diverged one, whose f already holds 1e6 x the lost fraction, a second time that much.
constexpr double kViolationPenalty = 1e6;

inline double Penalised(const optim::Evaluation& e) { return e.f + kViolationPenalty * e.violation; }

// The job file through the same parsing, defaults and validation as every tool of the project.
inline tuning::TuningJob LoadJob(const std::string& path) {
  return jobspec::ToTuningJob(jobspec::ParseJobText(jobspec::ReadFile(path), path));
}

class TimedProblem : public optim::Problem {
 public:
  explicit TimedProblem(std::shared_ptr<const tuning::TuningProblem> inner) : inner_(std::move(inner)) {}
  std::string Name() const override { return inner_->Name(); }
  int Dim() const override { return inner_->Dim(); }
  optim::Vector Lower() const override { return inner_->Lower(); }
  optim::Vector Upper() const override { return inner_->Upper(); }
  // Both entry points go to the inner problem's own: Evaluate is a batch of one (the scalar
  // kernel), EvaluateBatch runs the lockstep lanes.
  optim::Evaluation Evaluate(const optim::Vector& x) const override {
    const auto t0 = std::chrono::steady_clock::now();
    optim::Evaluation e = inner_->Evaluate(x);
    Account(t0, {e});
    return e;
  }
  std::vector<optim::Evaluation> EvaluateBatch(const std::vector<optim::Vector>& xs) const override {
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<optim::Evaluation> e = inner_->EvaluateBatch(xs);
    Account(t0, e);
    return e;
  }

  double sim_seconds() const { return static_cast<double>(sim_ns_.load()) * 1e-9; }
  std::uint64_t evaluations() const { return evaluations_.load(); }
  // Under the paper's objective these are the diverged flights, which end early and cost less.
  std::uint64_t infeasible() const { return infeasible_.load(); }
  const tuning::TuningProblem& inner() const { return *inner_; }

 private:
  void Account(std::chrono::steady_clock::time_point t0, const std::vector<optim::Evaluation>& e) const {
    const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - t0);
    sim_ns_ += static_cast<std::uint64_t>(ns.count());
    evaluations_ += e.size();
    for (const auto& one : e) infeasible_ += one.Feasible() ? 0 : 1;
  }
  std::shared_ptr<const tuning::TuningProblem> inner_;
  // Counters only: they change no result, and Problem's contract (concurrent const calls) holds.
  mutable std::atomic<std::uint64_t> sim_ns_{0}, evaluations_{0}, infeasible_{0};
};

}  // namespace peers
