#include "optim/optimizer.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numeric>
#include <stdexcept>
#include <tuple>

namespace optim {
namespace {

[[noreturn]] void Fail(const std::string& msg) { throw std::invalid_argument(msg); }

// The shortest of %.15g and %.17g that reads back as v: 0.7, not 0.69999999999999996.
std::string Num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.15g", v);
  if (std::strtod(buf, nullptr) != v) std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

}  // namespace

bool Better(const Evaluation& a, const Evaluation& b) {
  const bool a_failed = a.status == EvalStatus::kFailed, b_failed = b.status == EvalStatus::kFailed;
  if (a_failed != b_failed) return b_failed;
  if (a_failed) return false;
  const bool fa = a.Feasible(), fb = b.Feasible();
  if (fa != fb) return fa;
  if (!fa && a.violation != b.violation) return a.violation < b.violation;
  return a.f < b.f;
}

std::vector<Evaluation> Problem::EvaluateBatch(const std::vector<Vector>& xs) const {
  std::vector<Evaluation> out;
  out.reserve(xs.size());
  for (const Vector& x : xs) out.push_back(Evaluate(x));
  return out;
}

const char* AlgorithmName(Algorithm a) {
  switch (a) {
    case Algorithm::kGwo:
      return "gwo";
    case Algorithm::kDgwoa:
      return "dgwoa";
    case Algorithm::kPso:
      return "pso";
  }
  return "?";
}

const char* ScheduleName(OptimizerOptions::Schedule s) {
  switch (s) {
    case OptimizerOptions::Schedule::kLog:
      return "log";
    case OptimizerOptions::Schedule::kLinear:
      return "linear";
    case OptimizerOptions::Schedule::kLogLeaderMu:
      return "log-leader-mu";
  }
  return "?";
}

const char* ContractionName(OptimizerOptions::Contraction c) {
  switch (c) {
    case OptimizerOptions::Contraction::kLiteral:
      return "literal";
    case OptimizerOptions::Contraction::kGuarded:
      return "guarded";
    case OptimizerOptions::Contraction::kOff:
      return "off";
  }
  return "?";
}

const char* VelocityLimitName(OptimizerOptions::VelocityLimit v) {
  switch (v) {
    case OptimizerOptions::VelocityLimit::kAbsolute:
      return "absolute";
    case OptimizerOptions::VelocityLimit::kRangeFraction:
      return "range";
  }
  return "?";
}

Algorithm ParseAlgorithm(const std::string& name) {
  if (name == "gwo") return Algorithm::kGwo;
  if (name == "dgwoa") return Algorithm::kDgwoa;
  if (name == "pso") return Algorithm::kPso;
  Fail("optimizer.algorithm '" + name + "' is unknown; expected dgwoa, gwo or pso");
}

void OptimizerOptions::Validate() const {
  const bool wolves = algorithm != Algorithm::kPso;
  if (wolves && population < 4) {
    Fail("optimizer.population must be at least 4 for " + std::string(AlgorithmName(algorithm)) +
         " (three leaders and one follower), got " + std::to_string(population));
  }
  if (!wolves && population < 2) {
    Fail("optimizer.population must be at least 2 for pso, got " + std::to_string(population));
  }
  if (generations < 0) Fail("optimizer.generations must be >= 0, got " + std::to_string(generations));
  if (!std::isfinite(dgwoa_kappa) || dgwoa_kappa <= 0) {
    Fail("optimizer.dgwoa_kappa must be positive, got " + Num(dgwoa_kappa));
  }
  for (double w : dgwoa_fixed_weights) {
    if (!std::isfinite(w) || w < 0) Fail("optimizer.dgwoa_fixed_weights must be >= 0, got " + Num(w));
  }
  const double checks[5] = {pso_w_start, pso_w_end, pso_c1, pso_c2, pso_v_max};
  const char* names[5] = {"pso_w_start", "pso_w_end", "pso_c1", "pso_c2", "pso_v_max"};
  for (int i = 0; i < 5; ++i) {
    if (!std::isfinite(checks[i]) || checks[i] < 0) {
      Fail(std::string("optimizer.") + names[i] + " must be a finite number >= 0, got " + Num(checks[i]));
    }
  }
  if (!(pso_v_max > 0)) Fail("optimizer.pso_v_max must be positive, got " + Num(pso_v_max));
  if (!(pso_v_max_fraction > 0 && pso_v_max_fraction <= 1)) {
    Fail("optimizer.pso_v_max_fraction must lie in (0, 1], got " + Num(pso_v_max_fraction));
  }
  if (!(std::isfinite(epsilon_start) && epsilon_start >= 0)) {
    Fail("optimizer.epsilon_start must be a finite number >= 0, got " + Num(epsilon_start));
  }
  if (!(epsilon_until > 0 && epsilon_until <= 1)) {
    Fail("optimizer.epsilon_until must lie in (0, 1], got " + Num(epsilon_until));
  }
  if (!(contraction_warmup >= 0 && contraction_warmup <= 1)) {
    Fail("optimizer.contraction_warmup must lie in [0, 1], got " + Num(contraction_warmup));
  }
  if (!(contraction_expand_below >= 0 && contraction_expand_below < 0.5)) {
    Fail("optimizer.contraction_expand_below must lie in [0, 0.5) (contraction fires above 0.5), got " +
         Num(contraction_expand_below));
  }
  if (!(contraction_factor > 0 && contraction_factor <= 1)) {
    Fail("optimizer.contraction_factor must lie in (0, 1], got " + Num(contraction_factor));
  }
  if (!(contraction_min_fraction > 0 && contraction_min_fraction <= 1)) {
    Fail("optimizer.contraction_min_fraction must lie in (0, 1], got " + Num(contraction_min_fraction));
  }
}

Optimizer::Optimizer(const OptimizerOptions& options, Vector lower, Vector upper)
    : options_(options), lower_(std::move(lower)), upper_(std::move(upper)), rng_(options.seed) {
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
      Fail("dimension " + std::to_string(d) + " has lower bound " + Num(lower_[d]) +
           " above upper bound " + Num(upper_[d]));
    }
  }
  bounds_ = Box{lower_, upper_};
  state_.box = bounds_;
}

// Top 53 bits to [0, 1): the same numbers on every platform (std::uniform_real_distribution is
// implementation-defined).
double Optimizer::Uniform() { return static_cast<double>(rng_() >> 11) * (1.0 / 9007199254740992.0); }

double Optimizer::Epsilon() const {
  if (options_.epsilon_start <= 0) return 0;
  const double p = Progress(state_.generation);
  if (p >= options_.epsilon_until) return 0;
  const double r = 1.0 - p / options_.epsilon_until;
  return options_.epsilon_start * r * r;
}

bool Optimizer::BetterNow(const Evaluation& a, const Evaluation& b) const {
  const double eps = Epsilon();
  if (eps <= 0) return Better(a, b);
  const bool a_failed = a.status == EvalStatus::kFailed, b_failed = b.status == EvalStatus::kFailed;
  if (a_failed != b_failed) return b_failed;
  if (a_failed) return false;
  const bool fa = a.violation <= eps, fb = b.violation <= eps;
  if (fa != fb) return fa;
  if (!fa && a.violation != b.violation) return a.violation < b.violation;
  return a.f < b.f;
}

double Optimizer::Progress(int g) const {
  // Generation g >= 1 is produced by update T = g - 1 of T_max = generations - 2 updates, so the
  // schedules reach their end value exactly at the last generation.
  const int t_max = options_.generations - 2;
  if (t_max <= 0) return 0.0;
  return std::min(1.0, static_cast<double>(g - 1) / t_max);
}

double Optimizer::ConvergenceFactor(int g) const {
  const double p = Progress(g);
  const bool log_schedule = options_.algorithm == Algorithm::kDgwoa &&
                            options_.dgwoa_schedule == OptimizerOptions::Schedule::kLog;
  if (!log_schedule) return 2.0 - 2.0 * p;  // eq. 21
  // eq. 22, mu read as kappa: a = 2 (1 - ln(1 + kappa T / T_max)), clamped to [0, 2].
  const double a = 2.0 * (1.0 - std::log(1.0 + options_.dgwoa_kappa * p));
  return std::clamp(a, 0.0, 2.0);
}

std::array<double, 3> Optimizer::LeaderConvergenceFactors(int g) const {
  const bool per_leader = options_.algorithm == Algorithm::kDgwoa &&
                          options_.dgwoa_schedule == OptimizerOptions::Schedule::kLogLeaderMu;
  if (!per_leader) {
    const double a = ConvergenceFactor(g);
    return {a, a, a};
  }
  // eq. 22 with mu = mu_Omega (eq. 25), one factor per leader. mu_Omega lies in [0, 1), so a_Omega
  // ends between 2 (1 - ln 2) = 0.61 and 2: this reading never fully stops exploring.
  const double p = Progress(g);
  const std::array<double, 3> mu = LeaderMu();
  std::array<double, 3> a{};
  for (int l = 0; l < 3; ++l) a[l] = std::clamp(2.0 * (1.0 - std::log(1.0 + mu[l] * p)), 0.0, 2.0);
  return a;
}

double Optimizer::VelocityLimit(int d) const {
  if (options_.pso_velocity_limit == OptimizerOptions::VelocityLimit::kAbsolute) return options_.pso_v_max;
  return (upper_[d] - lower_[d]) * options_.pso_v_max_fraction;  // pagmo: vwidth = (ub - lb) * max_vel
}

double Optimizer::InertiaWeight(int g) const {
  return options_.pso_w_start - (options_.pso_w_start - options_.pso_w_end) * Progress(g);
}

std::array<double, 3> Optimizer::LeaderMu() const {
  std::array<double, 3> mu{};
  if (state_.leaders.size() < 3) return mu;
  for (int l = 0; l < 3; ++l) {
    const Vector& lead = state_.leaders[l].x;
    double sum = 0, max = 0;
    for (const Vector& x : state_.positions) {
      double d2 = 0;
      for (size_t d = 0; d < x.size(); ++d) d2 += (x[d] - lead[d]) * (x[d] - lead[d]);
      const double dist = std::sqrt(d2);
      sum += dist;  // eq. 23
      max = std::max(max, dist);  // eq. 24
    }
    const double mean = sum / state_.positions.size();
    mu[l] = max > 0 ? (max - mean) / max : 0.0;  // eq. 25
  }
  return mu;
}

std::array<double, 3> Optimizer::DgwoaWeights() const {
  const std::array<double, 3> fallback = options_.dgwoa_fixed_weights;
  if (options_.dgwoa_weights == OptimizerOptions::Weights::kFixed || state_.leaders.size() < 3) {
    return fallback;
  }
  const std::array<double, 3> mu = LeaderMu();
  const double total = mu[0] + mu[1] + mu[2];
  if (!(total > 0)) return fallback;
  return {mu[0] / total, mu[1] / total, mu[2] / total};  // eq. 26
}

const std::vector<Vector>& Optimizer::Ask() {
  if (state_.awaiting_results) return state_.positions;
  if (Finished()) Fail("the optimiser has finished its " + std::to_string(options_.generations) + " generations");
  if (state_.generation == 0) {
    ProposeInitial();
  } else if (options_.algorithm == Algorithm::kPso) {
    ProposeParticles();
  } else {
    ProposeWolves();
  }
  state_.awaiting_results = true;
  return state_.positions;
}

void Optimizer::ProposeInitial() {
  const int n = options_.population, dim = this->dim();
  state_.positions.assign(n, Vector(dim));
  for (int i = 0; i < n; ++i) {
    for (int d = 0; d < dim; ++d) {
      state_.positions[i][d] = lower_[d] + (upper_[d] - lower_[d]) * Uniform();
    }
  }
  if (options_.algorithm == Algorithm::kPso) state_.velocities.assign(n, Vector(dim, 0.0));
}

void Optimizer::ProposeWolves() {
  const int g = state_.generation;  // the generation being proposed (0-based index)
  const std::array<double, 3> a = LeaderConvergenceFactors(g);
  const bool dgwoa = options_.algorithm == Algorithm::kDgwoa;
  // Eq. 26 weights for DGWOA, the plain average of eq. 16 for GWO.
  const std::array<double, 3> w = dgwoa ? DgwoaWeights() : std::array<double, 3>{1.0, 1.0, 1.0};
  const int dim = this->dim();
  const Box& box = state_.box;
  for (Vector& x : state_.positions) {
    Vector next(dim, 0.0);
    for (int l = 0; l < 3; ++l) {
      const Vector& lead = state_.leaders[l].x;
      for (int d = 0; d < dim; ++d) {
        const double r1 = Uniform(), r2 = Uniform();
        const double big_a = 2.0 * a[l] * r1 - a[l];           // eq. 19
        const double c = 2.0 * r2;                              // eq. 20
        const double dist = std::abs(c * lead[d] - x[d]);       // eq. 18
        const double x_l = lead[d] - big_a * dist;              // eq. 17
        next[d] += dgwoa ? w[l] * x_l : x_l;
      }
    }
    for (int d = 0; d < dim; ++d) {
      const double v = dgwoa ? next[d] : next[d] / 3.0;  // eq. 16 (GWO) or the weighted sum (DGWOA)
      x[d] = std::clamp(v, box.lower[d], box.upper[d]);
    }
  }
}

void Optimizer::ProposeParticles() {
  const int g = state_.generation;
  const double w = InertiaWeight(g);
  const Vector& gbest = state_.leaders.front().x;
  const Box& box = state_.box;
  for (size_t i = 0; i < state_.positions.size(); ++i) {
    Vector& x = state_.positions[i];
    Vector& v = state_.velocities[i];
    const Vector& pb = state_.pbest[i].x;
    for (size_t d = 0; d < x.size(); ++d) {
      const double r1 = Uniform(), r2 = Uniform();
      double vd = w * v[d] + options_.pso_c1 * r1 * (pb[d] - x[d]) +
                  options_.pso_c2 * r2 * (gbest[d] - x[d]);  // eq. 12
      const double vmax = VelocityLimit(static_cast<int>(d));
      vd = std::clamp(vd, -vmax, vmax);
      v[d] = vd;
      x[d] = std::clamp(x[d] + vd, box.lower[d], box.upper[d]);  // eq. 13
    }
  }
}

GenerationStats Optimizer::Tell(const std::vector<Evaluation>& evals) {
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

  if (options_.algorithm == Algorithm::kPso) {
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
  } else {
    UpdateLeaders(evals);
  }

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
  switch (options_.contraction) {
    case OptimizerOptions::Contraction::kLiteral:
      if (2 * s.infeasible > static_cast<int>(evals.size())) {
        ContractBox();
        s.box_contracted = true;
      }
      break;
    case OptimizerOptions::Contraction::kGuarded:
      std::tie(s.box_contracted, s.box_expanded) = GuardedBoxUpdate(evals);
      break;
    case OptimizerOptions::Contraction::kOff:
      break;
  }
  return s;
}

// Elitist leaders: the best three of the previous leaders and the new batch (spec §9). The sort is
// stable over [previous leaders, batch in index order], so ties resolve the same way every time.
void Optimizer::UpdateLeaders(const std::vector<Evaluation>& evals) {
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

// Contract the search box around alpha by the factor, never below the minimum fraction of the
// original width, and keep it inside the original bounds.
void Optimizer::ContractBox() { ResizeBox(options_.contraction_factor); }

// Scales every dimension's width by `scale` around alpha, between the minimum fraction of the
// original width and the original width, shifted to stay inside the original bounds.
void Optimizer::ResizeBox(double scale) {
  const Vector& alpha = state_.leaders.front().x;
  const Box& box = state_.box;
  for (int d = 0; d < dim(); ++d) {
    const double full = upper_[d] - lower_[d];
    const double width = std::min(full, std::max((box.upper[d] - box.lower[d]) * scale,
                                                 options_.contraction_min_fraction * full));
    PlaceInterval(d, alpha[d], width);
  }
}

// Dimension d of the box becomes [centre - width/2, centre + width/2], shifted back inside the
// original bounds where it sticks out.
void Optimizer::PlaceInterval(int d, double centre, double width) {
  double lo = centre - 0.5 * width, hi = centre + 0.5 * width;
  if (lo < lower_[d]) {
    hi = std::min(upper_[d], hi + (lower_[d] - lo));
    lo = lower_[d];
  }
  if (hi > upper_[d]) {
    lo = std::max(lower_[d], lo - (hi - upper_[d]));
    hi = upper_[d];
  }
  state_.box.lower[d] = lo;
  state_.box.upper[d] = hi;
}

std::pair<bool, bool> Optimizer::GuardedBoxUpdate(const std::vector<Evaluation>& evals) {
  // The initial batch is uniform in the bounds: how much of it diverges measures the box, not the
  // search, so it does not count; nor do the batches of the first contraction_warmup of the run,
  // proposed while the search still explores on purpose (the wolves' a > 1 lets a candidate land
  // beyond its leader). Nor does a failed evaluation (a worker could not score it).
  const int proposed = state_.generation - 1;  // index of the batch just evaluated
  if (proposed < 1 || Progress(proposed) < options_.contraction_warmup) return {false, false};
  int counted = 0, infeasible = 0;
  for (const Evaluation& e : evals) {
    if (e.status == EvalStatus::kFailed) continue;
    ++counted;
    if (!e.Feasible()) ++infeasible;
  }
  if (counted == 0) return {false, false};
  const double fraction = static_cast<double>(infeasible) / counted;
  const Member& alpha = state_.leaders.front();
  // Contracting around an infeasible alpha would centre the search on a point known to be bad.
  if (fraction > 0.5 && alpha.eval.Feasible()) {
    ContractBox();
    return {true, false};
  }
  bool expanded = false;
  if (fraction <= options_.contraction_expand_below && (state_.box.lower != lower_ || state_.box.upper != upper_)) {
    ResizeBox(1.0 / options_.contraction_factor);
    expanded = true;
  }
  // A leader on a contracted edge is evidence that the box cuts off the way it is moving: re-centre
  // that dimension on alpha at the same width.
  const Box& box = state_.box;
  for (int d = 0; d < dim(); ++d) {
    const bool on_low = alpha.x[d] <= box.lower[d] && box.lower[d] > lower_[d];
    const bool on_high = alpha.x[d] >= box.upper[d] && box.upper[d] < upper_[d];
    if (!on_low && !on_high) continue;
    PlaceInterval(d, alpha.x[d], box.upper[d] - box.lower[d]);
    expanded = true;
  }
  return {false, expanded};
}

OptimizerState Optimizer::Save() const {
  OptimizerState s = state_;
  s.rng = rng_.Text();
  return s;
}

void Optimizer::Restore(const OptimizerState& s) {
  const size_t n = static_cast<size_t>(options_.population), dim = lower_.size();
  auto check_rows = [&](const std::vector<Vector>& rows, size_t expect, const char* what) {
    if (rows.size() != expect) {
      Fail(std::string("saved state has ") + std::to_string(rows.size()) + " " + what + "; expected " +
           std::to_string(expect));
    }
    for (const Vector& r : rows) {
      if (r.size() != dim) Fail(std::string("saved state has a ") + what + " row of the wrong dimension");
    }
  };
  // Every point the optimiser has proposed lies in the bounds (the box is inside them); a point
  // outside, or not finite, would move the box off the bounds when it contracts around it.
  auto check_inside = [&](const std::vector<Vector>& rows, const char* what) {
    for (const Vector& r : rows) {
      for (size_t d = 0; d < dim; ++d) {
        if (!(r[d] >= lower_[d] && r[d] <= upper_[d])) {
          Fail(std::string("saved state has ") + what + " outside the bounds in dimension " + std::to_string(d));
        }
      }
    }
  };
  auto check_members = [&](const std::vector<Member>& ms, size_t expect, const char* what) {
    std::vector<Vector> rows;
    for (const Member& m : ms) rows.push_back(m.x);
    check_rows(rows, expect, what);
    check_inside(rows, what);
  };
  // Everything Ask and Tell index into, with the shapes this optimiser gives it: a stored
  // checkpoint that does not fit (another job's, a damaged one) is refused, not run out of bounds.
  if (s.generation < 0 || s.last_improvement_generation < 0 || s.last_improvement_generation > s.generation) {
    Fail("saved state has generation " + std::to_string(s.generation) + " and last improvement at " +
         std::to_string(s.last_improvement_generation));
  }
  const bool pso = options_.algorithm == Algorithm::kPso;
  const bool proposed = s.generation > 0 || s.awaiting_results;
  // Before the first Ask the batch and the velocities are drawn afresh: only their shape counts.
  check_rows(s.positions, proposed ? n : s.positions.size(), "positions");
  check_rows(s.velocities, pso && proposed ? n : s.velocities.size(), "velocities");
  if (proposed) check_inside(s.positions, "positions");
  for (const Vector& v : s.velocities) {
    for (double x : v) {
      if (!std::isfinite(x)) Fail("saved state has velocities that are not finite");
    }
  }
  // After the first Tell: PSO keeps every particle's best and the global best; the wolves keep
  // the best three (the population is at least 4).
  check_members(s.pbest, pso && s.generation > 0 ? n : 0, "personal bests");
  check_members(s.leaders, s.generation == 0 ? 0 : pso ? 1 : 3, "leaders");
  if (s.box.lower.size() != dim || s.box.upper.size() != dim) Fail("saved state has a box of the wrong dimension");
  for (size_t d = 0; d < dim; ++d) {
    if (!(lower_[d] <= s.box.lower[d] && s.box.lower[d] <= s.box.upper[d] && s.box.upper[d] <= upper_[d])) {
      Fail("saved state has a box outside the bounds in dimension " + std::to_string(d));
    }
  }
  Mt19937_64 rng;
  if (!rng.Read(s.rng)) Fail("saved state has an unreadable generator state");
  rng_ = rng;
  state_ = s;
}

}  // namespace optim
