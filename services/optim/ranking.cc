#include "optim/ranking.h"

namespace optim {
namespace {

// The feasibility rules with `feasible` deciding which candidates count as feasible.
template <typename Feasible>
bool Rank(const Evaluation& a, const Evaluation& b, Feasible feasible) {
  const bool a_failed = a.status == EvalStatus::kFailed, b_failed = b.status == EvalStatus::kFailed;
  if (a_failed != b_failed) return b_failed;
  if (a_failed) return false;
  const bool fa = feasible(a), fb = feasible(b);
  if (fa != fb) return fa;
  if (!fa && a.violation != b.violation) return a.violation < b.violation;
  return a.f < b.f;
}

}  // namespace

bool Better(const Evaluation& a, const Evaluation& b) {
  return Rank(a, b, [](const Evaluation& e) { return e.Feasible(); });
}

bool BetterAt(const Evaluation& a, const Evaluation& b, double epsilon) {
  if (epsilon <= 0) return Better(a, b);
  return Rank(a, b, [epsilon](const Evaluation& e) { return e.violation <= epsilon; });
}

double EpsilonLevel(const EpsilonOptions& o, double progress) {
  if (o.start <= 0 || progress >= o.until) return 0;
  const double r = 1.0 - progress / o.until;
  return o.start * r * r;
}

}  // namespace optim
