#include "optim/box.h"

#include <algorithm>

namespace optim {
namespace {

// Dimension d of the box becomes [centre - width/2, centre + width/2], shifted back inside the
// original bounds where it sticks out.
void PlaceInterval(const Box& bounds, int d, double centre, double width, Box& box) {
  double lo = centre - 0.5 * width, hi = centre + 0.5 * width;
  if (lo < bounds.lower[d]) {
    hi = std::min(bounds.upper[d], hi + (bounds.lower[d] - lo));
    lo = bounds.lower[d];
  }
  if (hi > bounds.upper[d]) {
    lo = std::max(bounds.lower[d], lo - (hi - bounds.upper[d]));
    hi = bounds.upper[d];
  }
  box.lower[d] = lo;
  box.upper[d] = hi;
}

// Scales every dimension's width by `scale` around alpha, between the minimum fraction of the
// original width and the original width, shifted to stay inside the original bounds.
void ResizeBox(const ContractionOptions& o, const Box& bounds, const Vector& alpha, double scale, Box& box) {
  for (size_t d = 0; d < alpha.size(); ++d) {
    const double full = bounds.upper[d] - bounds.lower[d];
    const double width =
        std::min(full, std::max((box.upper[d] - box.lower[d]) * scale, o.min_fraction * full));
    PlaceInterval(bounds, static_cast<int>(d), alpha[d], width, box);
  }
}

BoxChange GuardedUpdate(const ContractionOptions& o, const Box& bounds, const Member& alpha,
                        const std::vector<Evaluation>& evals, int proposed, double progress, Box& box) {
  // The initial batch is uniform in the bounds: how much of it diverges measures the box, not the
  // search, so it does not count; nor do the batches of the first `warmup` of the run, proposed
  // while the search still explores on purpose (the wolves' a > 1 lets a candidate land beyond
  // its leader). Nor does a failed evaluation (a worker could not score it).
  if (proposed < 1 || progress < o.warmup) return {};
  int counted = 0, infeasible = 0;
  for (const Evaluation& e : evals) {
    if (e.status == EvalStatus::kFailed) continue;
    ++counted;
    if (!e.Feasible()) ++infeasible;
  }
  if (counted == 0) return {};
  const double fraction = static_cast<double>(infeasible) / counted;
  // Contracting around an infeasible alpha would centre the search on a point known to be bad.
  if (fraction > 0.5 && alpha.eval.Feasible()) {
    ResizeBox(o, bounds, alpha.x, o.factor, box);
    return {true, false};
  }
  BoxChange change;
  if (fraction <= o.expand_below && (box.lower != bounds.lower || box.upper != bounds.upper)) {
    ResizeBox(o, bounds, alpha.x, 1.0 / o.factor, box);
    change.expanded = true;
  }
  // A leader on a contracted edge is evidence that the box cuts off the way it is moving: re-centre
  // that dimension on alpha at the same width.
  for (size_t d = 0; d < alpha.x.size(); ++d) {
    const bool on_low = alpha.x[d] <= box.lower[d] && box.lower[d] > bounds.lower[d];
    const bool on_high = alpha.x[d] >= box.upper[d] && box.upper[d] < bounds.upper[d];
    if (!on_low && !on_high) continue;
    PlaceInterval(bounds, static_cast<int>(d), alpha.x[d], box.upper[d] - box.lower[d], box);
    change.expanded = true;
  }
  return change;
}

}  // namespace

BoxChange UpdateBox(const ContractionOptions& o, const Box& bounds, const Member& alpha,
                    const std::vector<Evaluation>& evals, int proposed, double progress, Box& box) {
  switch (o.rule) {
    case ContractionOptions::Rule::kLiteral: {
      const long infeasible = std::count_if(evals.begin(), evals.end(), [](const Evaluation& e) { return !e.Feasible(); });
      if (2 * infeasible <= static_cast<long>(evals.size())) return {};
      ResizeBox(o, bounds, alpha.x, o.factor, box);
      return {true, false};
    }
    case ContractionOptions::Rule::kGuarded:
      return GuardedUpdate(o, bounds, alpha, evals, proposed, progress, box);
    case ContractionOptions::Rule::kOff:
      break;
  }
  return {};
}

}  // namespace optim
