#include "optim/problem.h"

namespace optim {

std::vector<Evaluation> Problem::EvaluateBatch(const std::vector<Vector>& xs) const {
  std::vector<Evaluation> out;
  out.reserve(xs.size());
  for (const Vector& x : xs) out.push_back(Evaluate(x));
  return out;
}

}  // namespace optim
