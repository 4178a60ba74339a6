#include "optim/pso.h"

#include <algorithm>

namespace optim {

double Pso::VelocityLimit(int d) const {
  if (options_.pso.velocity_limit == PsoOptions::VelocityLimit::kAbsolute) return options_.pso.v_max;
  return (upper_[d] - lower_[d]) * options_.pso.v_max_fraction;  // pagmo: vwidth = (ub - lb) * max_vel
}

double Pso::InertiaWeight(int g) const {
  return options_.pso.w_start - (options_.pso.w_start - options_.pso.w_end) * Progress(g);
}

void Pso::StartPopulation() { state_.velocities.assign(options_.population, Vector(dim(), 0.0)); }

void Pso::Propose() {
  const double w = InertiaWeight(state_.generation);
  const Vector& gbest = state_.leaders.front().x;
  const Box& box = state_.box;
  for (size_t i = 0; i < state_.positions.size(); ++i) {
    Vector& x = state_.positions[i];
    Vector& v = state_.velocities[i];
    const Vector& pb = state_.pbest[i].x;
    for (size_t d = 0; d < x.size(); ++d) {
      const double r1 = Uniform(), r2 = Uniform();
      double vd = w * v[d] + options_.pso.c1 * r1 * (pb[d] - x[d]) + options_.pso.c2 * r2 * (gbest[d] - x[d]);  // eq. 12
      const double vmax = VelocityLimit(static_cast<int>(d));
      vd = std::clamp(vd, -vmax, vmax);
      v[d] = vd;
      x[d] = std::clamp(x[d] + vd, box.lower[d], box.upper[d]);  // eq. 13
    }
  }
}

void Pso::Absorb(const std::vector<Evaluation>& evals) {
  if (state_.pbest.empty()) {
    for (size_t i = 0; i < evals.size(); ++i) state_.pbest.push_back({state_.positions[i], evals[i]});
  } else {
    for (size_t i = 0; i < evals.size(); ++i) {
      if (BetterNow(evals[i], state_.pbest[i].eval)) state_.pbest[i] = {state_.positions[i], evals[i]};
    }
  }
  size_t best = 0;
  for (size_t i = 1; i < state_.pbest.size(); ++i) {
    if (BetterNow(state_.pbest[i].eval, state_.pbest[best].eval)) best = i;
  }
  state_.leaders = {state_.pbest[best]};
}

// Every particle's velocity once a batch is proposed; every particle's best and the global best
// after the first Tell.
Algorithm::Shape Pso::StateShape(const OptimizerState& s, bool proposed) const {
  const long n = options_.population;
  return Shape{proposed ? n : -1, s.generation > 0 ? n : 0, s.generation == 0 ? 0 : 1};
}

}  // namespace optim
