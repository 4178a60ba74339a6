#include "optim/algorithm.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "optim/ranking.h"

namespace optim {
namespace {

[[noreturn]] void Fail(const std::string& msg) { throw std::invalid_argument(msg); }

}  // namespace

Algorithm::Algorithm(const char* name, const OptimizerOptions& options, Vector lower, Vector upper)
    : options_(options), lower_(std::move(lower)), upper_(std::move(upper)), rng_(options.seed) {
  // A broken invariant of this library, not a user's error: the registry builds each class from
  // options that name it.
  if (options_.algorithm != name) {
    Fail(std::string("options for '") + options_.algorithm + "' given to the " + name + " algorithm");
  }
  options_.Validate();
  if (lower_.empty()) Fail("the problem has no dimensions (0 bounds given)");
  if (lower_.size() != upper_.size()) {
    Fail("lower bounds have " + std::to_string(lower_.size()) + " entries, upper bounds " +
         std::to_string(upper_.size()));
  }
  for (size_t d = 0; d < lower_.size(); ++d) {
    if (!std::isfinite(lower_[d]) || !std::isfinite(upper_[d])) {
      Fail("bound of dimension " + std::to_string(d) + " is not finite: [" + Num(lower_[d]) + ", " +
           Num(upper_[d]) + "]");
    }
    if (lower_[d] > upper_[d]) {
      Fail("dimension " + std::to_string(d) + " has lower bound " + Num(lower_[d]) + " above upper bound " +
           Num(upper_[d]));
    }
  }
  if (!options_.start.empty()) {
    if (options_.start.size() != lower_.size()) {
      Fail("optimizer.start has " + std::to_string(options_.start.size()) + " values for " +
           std::to_string(lower_.size()) + " free parameters");
    }
    for (size_t d = 0; d < lower_.size(); ++d) {
      const double v = options_.start[d];
      if (!(v >= lower_[d] && v <= upper_[d])) {
        Fail("optimizer.start[" + std::to_string(d) + "] = " + Num(v) + " lies outside its range [" + Num(lower_[d]) +
             ", " + Num(upper_[d]) + "]");
      }
    }
  }
  bounds_ = Box{lower_, upper_};
  state_.box = bounds_;
}

// Top 53 bits to [0, 1): the same numbers on every platform (std::uniform_real_distribution is
// implementation-defined).
double Algorithm::Uniform() { return static_cast<double>(rng_() >> 11) * (1.0 / 9007199254740992.0); }

double Algorithm::Progress(int g) const {
  const int t_max = options_.generations - 2;
  if (t_max <= 0) return 0.0;
  return std::min(1.0, static_cast<double>(g - 1) / t_max);
}

bool Algorithm::BetterNow(const Evaluation& a, const Evaluation& b) const {
  return BetterAt(a, b, EpsilonLevel(options_.epsilon, Progress(state_.generation)));
}

const std::vector<Vector>& Algorithm::Ask() {
  if (state_.awaiting_results) return state_.positions;
  if (Finished()) Fail("the optimiser has finished its " + std::to_string(options_.generations) + " generations");
  if (state_.generation == 0) {
    const int n = options_.population, dims = dim();
    state_.positions.assign(n, Vector(dims));
    const Vector& s = options_.start;
    for (int i = 0; i < n; ++i) {
      for (int d = 0; d < dims; ++d) {
        const double width = upper_[d] - lower_[d];
        // One draw per member and dimension either way, so a warm start changes no other draw's place.
        const double u = Uniform();
        state_.positions[i][d] = s.empty() ? lower_[d] + width * u
                                 : i == 0  ? s[d]
                                           : std::clamp(s[d] + options_.start_spread * width * (2 * u - 1), lower_[d], upper_[d]);
      }
    }
    StartPopulation();
  } else {
    Propose();
  }
  state_.awaiting_results = true;
  return state_.positions;
}

GenerationStats Algorithm::Tell(const std::vector<Evaluation>& evals) {
  if (!state_.awaiting_results) Fail("Tell() without a pending Ask()");
  if (evals.size() != state_.positions.size()) {
    Fail("Tell() got " + std::to_string(evals.size()) + " evaluations for a batch of " +
         std::to_string(state_.positions.size()));
  }
  state_.awaiting_results = false;
  state_.generation += 1;
  state_.evaluations += evals.size();

  const Member* before = Best();
  const Evaluation best_before = before ? before->eval : Evaluation{};
  const bool had_best = before != nullptr;
  Absorb(evals);

  GenerationStats s;
  s.generation = state_.generation;
  s.evaluations = state_.evaluations;
  const Member& best = state_.leaders.front();
  s.best_f = best.eval.f;
  s.best_feasible = best.eval.Feasible();
  if (!had_best || Better(best.eval, best_before)) state_.last_improvement_generation = state_.generation;
  double sum = 0, sum2 = 0;
  int finite = 0;
  for (const Evaluation& e : evals) {
    if (!e.Feasible()) ++s.infeasible;
    if (std::isfinite(e.f) && e.status != EvalStatus::kFailed) {
      sum += e.f;
      ++finite;
    }
  }
  if (finite > 0) {
    s.mean_f = sum / finite;
    for (const Evaluation& e : evals) {
      if (std::isfinite(e.f) && e.status != EvalStatus::kFailed) sum2 += (e.f - s.mean_f) * (e.f - s.mean_f);
    }
    s.std_f = std::sqrt(sum2 / finite);
  }
  const int proposed = state_.generation - 1;  // index of the batch just evaluated
  const BoxChange change =
      UpdateBox(options_.contraction, bounds_, best, evals, proposed, Progress(proposed), state_.box);
  s.box_contracted = change.contracted;
  s.box_expanded = change.expanded;
  return s;
}

void Algorithm::RestoreOwn(const OptimizerState& s) {
  if (!s.arrays.empty()) Fail("saved state has arrays ('" + s.arrays.begin()->first + "') that " + options_.algorithm + " does not keep");
}

OptimizerState Algorithm::Save() const {
  OptimizerState s = state_;
  s.rng = rng_.Text();
  SaveOwn(s);
  return s;
}

void Algorithm::Restore(const OptimizerState& s) {
  const size_t dims = lower_.size();
  auto check_rows = [&](const std::vector<Vector>& rows, long expect, const char* what) {
    if (expect >= 0 && rows.size() != static_cast<size_t>(expect)) {
      Fail(std::string("saved state has ") + std::to_string(rows.size()) + " " + what + "; expected " +
           std::to_string(expect));
    }
    for (const Vector& r : rows) {
      if (r.size() != dims) Fail(std::string("saved state has a ") + what + " row of the wrong dimension");
    }
  };
  // Every point the optimiser has proposed lies in the bounds (the box is inside them); a point
  // outside, or not finite, would move the box off the bounds when it contracts around it.
  auto check_inside = [&](const std::vector<Vector>& rows, const char* what) {
    for (const Vector& r : rows) {
      for (size_t d = 0; d < dims; ++d) {
        if (!(r[d] >= lower_[d] && r[d] <= upper_[d])) {
          Fail(std::string("saved state has ") + what + " outside the bounds in dimension " + std::to_string(d));
        }
      }
    }
  };
  auto check_members = [&](const std::vector<Member>& ms, long expect, const char* what) {
    std::vector<Vector> rows;
    for (const Member& m : ms) rows.push_back(m.x);
    check_rows(rows, expect, what);
    check_inside(rows, what);
  };
  // Everything Ask and Tell index into, with the shapes this algorithm gives it: a stored
  // checkpoint that does not fit (another job's, a damaged one) is refused, not run out of bounds.
  if (s.generation < 0 || s.last_improvement_generation < 0 || s.last_improvement_generation > s.generation) {
    Fail("saved state has generation " + std::to_string(s.generation) + " and last improvement at " +
         std::to_string(s.last_improvement_generation));
  }
  const bool proposed = s.generation > 0 || s.awaiting_results;
  const Shape shape = StateShape(s, proposed);
  // Before the first Ask the batch is drawn afresh: only its shape counts.
  check_rows(s.positions, proposed ? options_.population : -1, "positions");
  check_rows(s.velocities, shape.velocities, "velocities");
  if (proposed) check_inside(s.positions, "positions");
  for (const Vector& v : s.velocities) {
    for (double x : v) {
      if (!std::isfinite(x)) Fail("saved state has velocities that are not finite");
    }
  }
  check_members(s.pbest, shape.pbest, "personal bests");
  check_members(s.leaders, shape.leaders, "leaders");
  if (s.box.lower.size() != dims || s.box.upper.size() != dims) Fail("saved state has a box of the wrong dimension");
  for (size_t d = 0; d < dims; ++d) {
    if (!(lower_[d] <= s.box.lower[d] && s.box.lower[d] <= s.box.upper[d] && s.box.upper[d] <= upper_[d])) {
      Fail("saved state has a box outside the bounds in dimension " + std::to_string(d));
    }
  }
  Mt19937_64 rng;
  if (!rng.Read(s.rng)) Fail("saved state has an unreadable generator state");
  RestoreOwn(s);
  rng_ = rng;
  state_ = s;
  state_.arrays.clear();  // the algorithm holds its own part; Save writes it afresh
}

}  // namespace optim
