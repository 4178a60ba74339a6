// The meeting point of problems, evaluators and optimisers (pagmo-style): a problem scores
// candidates; a batch evaluator scores a whole generation (serially, on a thread pool, or on
// remote workers); an optimiser only ever sees the evaluations, by index.
#pragma once

#include <string>
#include <vector>

namespace optim {

enum class EvalStatus { kOk = 0, kInfeasible = 1, kFailed = 2 };

struct Evaluation {
  double f = 0;          // objective, minimised
  double violation = 0;  // 0 for a feasible candidate, > 0 measures how infeasible it is
  EvalStatus status = EvalStatus::kOk;

  bool Feasible() const { return status == EvalStatus::kOk && violation == 0; }
};

// The feasibility rules of spec §9 (optim/ranking.cc): feasible beats infeasible; two feasible candidates compare by
// f; two infeasible ones by violation, then f. A failed evaluation loses to everything.
bool Better(const Evaluation& a, const Evaluation& b);

using Vector = std::vector<double>;

// A candidate and its evaluation: a leader, a personal best, the best of a run.
struct Member {
  Vector x;
  Evaluation eval;
};

class Problem {
 public:
  virtual ~Problem() = default;
  virtual std::string Name() const = 0;
  virtual int Dim() const = 0;
  virtual Vector Lower() const = 0;
  virtual Vector Upper() const = 0;
  // Must be safe to call concurrently.
  virtual Evaluation Evaluate(const Vector& x) const = 0;
  // A problem that scores several candidates more cheaply together overrides this.
  virtual std::vector<Evaluation> EvaluateBatch(const std::vector<Vector>& xs) const;
  // Known optimum, when there is one (benchmark functions).
  virtual bool HasKnownMinimum() const { return false; }
  virtual double KnownMinimum() const { return 0; }
};

class BatchEvaluator {
 public:
  virtual ~BatchEvaluator() = default;
  // One evaluation per candidate, in the candidates' order.
  virtual std::vector<Evaluation> Evaluate(const std::vector<Vector>& candidates) = 0;
};

class SerialEvaluator : public BatchEvaluator {
 public:
  explicit SerialEvaluator(const Problem& problem) : problem_(problem) {}
  std::vector<Evaluation> Evaluate(const std::vector<Vector>& candidates) override {
    return problem_.EvaluateBatch(candidates);
  }

 private:
  const Problem& problem_;
};

}  // namespace optim
