#include "optim/gwo.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace optim {

double Gwo::ConvergenceFactor(int g) const { return 2.0 - 2.0 * Progress(g); }  // eq. 21

std::array<double, 3> Gwo::LeaderConvergenceFactors(int g) const {
  const double a = ConvergenceFactor(g);
  return {a, a, a};
}

std::array<double, 3> Gwo::LeaderMu() const {
  std::array<double, 3> mu{};
  if (state_.leaders.size() < 3) return mu;
  for (int l = 0; l < 3; ++l) {
    const Vector& lead = state_.leaders[l].x;
    double sum = 0, max = 0;
    for (const Vector& x : state_.positions) {
      double d2 = 0;
      for (size_t d = 0; d < x.size(); ++d) d2 += (x[d] - lead[d]) * (x[d] - lead[d]);
      const double dist = std::sqrt(d2);
      sum += dist;                  // eq. 23
      max = std::max(max, dist);    // eq. 24
    }
    const double mean = sum / state_.positions.size();
    mu[l] = max > 0 ? (max - mean) / max : 0.0;  // eq. 25
  }
  return mu;
}

void Gwo::Propose() {
  const int g = state_.generation;  // the generation being proposed (0-based index)
  const std::array<double, 3> a = LeaderConvergenceFactors(g);
  const std::optional<std::array<double, 3>> w = LeaderWeights();
  const int dims = dim();
  const Box& box = state_.box;
  for (Vector& x : state_.positions) {
    Vector next(dims, 0.0);
    for (int l = 0; l < 3; ++l) {
      const Vector& lead = state_.leaders[l].x;
      for (int d = 0; d < dims; ++d) {
        const double r1 = Uniform(), r2 = Uniform();
        const double big_a = 2.0 * a[l] * r1 - a[l];       // eq. 19
        const double c = 2.0 * r2;                          // eq. 20
        const double dist = std::abs(c * lead[d] - x[d]);   // eq. 18
        const double x_l = lead[d] - big_a * dist;          // eq. 17
        next[d] += w ? (*w)[l] * x_l : x_l;
      }
    }
    for (int d = 0; d < dims; ++d) {
      const double v = w ? next[d] : next[d] / 3.0;  // the weighted sum, or eq. 16's average
      x[d] = std::clamp(v, box.lower[d], box.upper[d]);
    }
  }
}

// Elitist leaders: the best three of the previous leaders and the new batch (spec §9). The sort is
// stable over [previous leaders, batch in index order], so ties resolve the same way every time.
void Gwo::Absorb(const std::vector<Evaluation>& evals) {
  std::vector<Member> pool = state_.leaders;
  for (size_t i = 0; i < evals.size(); ++i) pool.push_back({state_.positions[i], evals[i]});
  std::vector<size_t> order(pool.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return BetterNow(pool[a].eval, pool[b].eval); });
  std::vector<Member> leaders;
  for (size_t k = 0; k < 3 && k < order.size(); ++k) leaders.push_back(pool[order[k]]);
  state_.leaders = std::move(leaders);
}

// The wolves keep the best three after the first Tell (the population is at least 4).
Algorithm::Shape Gwo::StateShape(const OptimizerState& s, bool) const {
  return Shape{-1, 0, s.generation == 0 ? 0 : 3};
}

}  // namespace optim
