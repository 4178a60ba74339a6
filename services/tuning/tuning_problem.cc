#include "tuning/tuning_problem.h"

#include <algorithm>
#include <chrono>
#include <functional>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "common/check.h"
#include "stability/stability.h"

namespace tuning {

QualityCheck CheckQuality(const TuningJob& job, const quadsim::Params& params,
                          const std::vector<quadsim::Metrics>& per_scenario) {
  const ObjectiveSpec& o = job.objective;
  QualityCheck q;
  auto excess = [](double v, double limit, double scale) { return v > limit ? (v - limit) / scale : 0.0; };
  for (size_t s = 0; s < per_scenario.size(); ++s) {
    const quadsim::Metrics& m = per_scenario[s];
    if (m.status != quadsim::SimStatus::kOk) continue;  // divergence has its own violation
    for (const FlightTerm& t : FlightTerms()) {
      q.violation += excess(m.*t.metric, o.*t.limit, t.scale(job.scenarios[s]));
    }
  }
  // The hover linearisation depends on the plant and the controller options only: scenarios
  // that share them (the usual case) share one analysis.
  auto same = [](const quadsim::Scenario& a, const quadsim::Scenario& b) {
    const quadsim::PlantParams &p = a.plant, &r = b.plant;
    const quadsim::ControllerOptions &c = a.controller, &d = b.controller;
    return p.mass_kg == r.mass_kg && p.arm_m == r.arm_m && p.thrust_coeff == r.thrust_coeff &&
           p.drag_coeff == r.drag_coeff && p.ixx == r.ixx && p.iyy == r.iyy && p.izz == r.izz &&
           p.rotor_inertia == r.rotor_inertia && p.drag_x == r.drag_x && p.drag_y == r.drag_y &&
           p.drag_z == r.drag_z && p.gravity == r.gravity && p.rotor_speed_max == r.rotor_speed_max &&
           c.tilt_max_rad == d.tilt_max_rad && c.integral_max == d.integral_max &&
           c.control_divider == d.control_divider && c.anti_windup == d.anti_windup &&
           c.feedforward == d.feedforward && c.model.mass_kg == d.model.mass_kg && c.model.ixx == d.model.ixx &&
           c.model.iyy == d.model.iyy && c.model.izz == d.model.izz && c.model.drag_x == d.model.drag_x &&
           c.model.drag_y == d.model.drag_y && c.model.drag_z == d.model.drag_z &&
           c.model.thrust_coeff == d.model.thrust_coeff && p.frame == r.frame &&
           p.rotors == r.rotors && p.rotor_speed_min == r.rotor_speed_min && p.motor_tau_up_s == r.motor_tau_up_s && p.motor_tau_down_s == r.motor_tau_down_s &&
           a.dt_s == b.dt_s && c.delay_periods == d.delay_periods && c.estimator_cutoff_hz == d.estimator_cutoff_hz &&
           c.rate_cutoff_hz == d.rate_cutoff_hz && c.d_cutoff_hz == d.d_cutoff_hz;
  };
  std::vector<size_t> plants;
  for (size_t i = 0; i < job.scenarios.size(); ++i) {
    bool seen = false;
    for (size_t j : plants) seen = seen || same(job.scenarios[i], job.scenarios[j]);
    if (!seen) plants.push_back(i);
  }
  if (o.require_stable_hover) {
    q.spectral_abscissa = -INFINITY;
    for (size_t i : plants) {
      const stability::LinearAnalysis lin = stability::LinearizeAtHover(job.scenarios[i], params);
      q.spectral_abscissa = std::max(q.spectral_abscissa, lin.spectral_abscissa);
      q.min_damping_ratio = std::min(q.min_damping_ratio, lin.min_damping_ratio);
    }
    // A non-finite abscissa (a parameter set the Jacobian cannot be formed for) is unstable.
    if (!std::isfinite(q.spectral_abscissa)) q.spectral_abscissa = 1e3;
    q.violation += std::max(0.0, q.spectral_abscissa + o.stability_margin_per_s);
    q.violation += std::max(0.0, o.min_damping_ratio - q.min_damping_ratio);
  }
  if (o.HasMarginLimits()) {
    // The margins of every loop of every plant, on a grid coarse enough for a search (400
    // frequencies; each crossing is refined by bisection either way). A loop that is unstable
    // closed as it is has no margin: a violation of 1 for each limit.
    stability::MarginOptions mo;
    mo.grid_points = kObjectiveMarginGrid;
    for (size_t i : plants) {
      for (const stability::LoopMargins& m : stability::PlantInputMargins(job.scenarios[i], params, mo)) {
        if (!m.closed_loop_stable) {
          q.violation += 1.0;
          q.gain_margin_db = q.phase_margin_deg = q.delay_margin_ms = q.disk_margin = 0;
          q.sensitivity_peak = INFINITY;
          continue;
        }
        q.gain_margin_db = std::min({q.gain_margin_db, m.gain_margin_up_db(), m.gain_margin_down_db()});
        q.phase_margin_deg = std::min(q.phase_margin_deg, m.phase_margin_deg);
        q.delay_margin_ms = std::min(q.delay_margin_ms, 1e3 * m.delay_margin_s);
        q.disk_margin = std::min(q.disk_margin, m.disk_margin);
        q.sensitivity_peak = std::max(q.sensitivity_peak, m.sensitivity_peak);
      }
    }
    auto below = [](double v, double limit) { return limit > 0 && v < limit ? (limit - v) / limit : 0.0; };
    q.violation += below(q.gain_margin_db, o.min_gain_margin_db) + below(q.phase_margin_deg, o.min_phase_margin_deg) +
                   below(q.delay_margin_ms, o.min_delay_margin_ms) + below(q.disk_margin, o.min_disk_margin);
    if (q.sensitivity_peak > o.max_sensitivity_peak) {
      q.violation += std::min(1.0, (q.sensitivity_peak - o.max_sensitivity_peak) / o.max_sensitivity_peak);
    }
  }
  return q;
}

optim::Evaluation CombineMetrics(const TuningJob& job, const quadsim::Params& params,
                                 const std::vector<quadsim::Metrics>& per_scenario) {
  optim::Evaluation e;
  const ObjectiveSpec& o = job.objective;
  double f = 0, violation = 0;
  std::vector<double> fs, all(per_scenario.size());
  const bool grouped = !job.groups.empty();
  for (size_t s = 0; s < per_scenario.size(); ++s) {
    const quadsim::Metrics& m = per_scenario[s];
    const double w = job.scenario_weights.empty() ? 1.0 : job.scenario_weights[s];
    // Penalties are skipped when zero so the paper's objective keeps its exact bits.
    double fm = m.f;
    for (const FlightTerm& t : FlightTerms()) {
      if (o.*t.penalty > 0) fm += o.*t.penalty * m.*t.metric;
    }
    all[s] = fm;
    if (grouped) {
      // combined below, group by group
    } else if (job.aggregate == Aggregate::kMax) {
      f = s == 0 ? fm : std::max(f, fm);
    } else if (job.aggregate == Aggregate::kWorstMean) {
      fs.push_back(fm);
    } else {
      f += w * fm;
    }
    if (m.status == quadsim::SimStatus::kDiverged) {
      const double t_f = job.scenarios[s].t_final_s;
      violation += (t_f - m.t_end_s) / t_f + 1e-9;  // strictly positive even at the last step
    }
  }
  if (grouped) {
    // One score per group of draws and per scenario outside a group, in the job's order, each with
    // its scenario's weight; then the job's rule over them.
    std::vector<std::pair<double, double>> units;  // (score, weight)
    size_t s = 0;
    for (const DrawGroup& g : job.groups) {
      for (; s < static_cast<size_t>(g.first); ++s) units.push_back({all[s], job.scenario_weights[s]});
      const std::vector<double> draws(all.begin() + g.first, all.begin() + g.first + g.count);
      units.push_back({AggregateDraws(g, draws), job.scenario_weights[static_cast<size_t>(g.first)]});
      s = static_cast<size_t>(g.first + g.count);
    }
    for (; s < all.size(); ++s) units.push_back({all[s], job.scenario_weights[s]});
    for (size_t u = 0; u < units.size(); ++u) {
      if (job.aggregate == Aggregate::kMax) {
        f = u == 0 ? units[u].first : std::max(f, units[u].first);
      } else if (job.aggregate == Aggregate::kWorstMean) {
        fs.push_back(units[u].first);
      } else {
        f += units[u].second * units[u].first;
      }
    }
  }
  if (job.aggregate == Aggregate::kWorstMean) {
    std::sort(fs.begin(), fs.end(), std::greater<double>());
    const size_t k = std::min(fs.size(), static_cast<size_t>(std::max(1, job.worst_k)));
    for (size_t i = 0; i < k; ++i) f += fs[i];
    f /= static_cast<double>(k);
  }
  if (job.require_certificate) violation += quadsim::CertificateViolation(quadsim::Certify(params));
  // Quality limits rank below divergence: any candidate that completes every simulation beats
  // one that does not, whatever its limits say (1 + ... for divergence, q / (1 + q) < 1 for the
  // limits). Without limits (the paper's preset) the violation is the paper's, bit for bit.
  if (job.objective.HasLimits()) {
    if (violation > 0) violation += 1.0;
    const double q = CheckQuality(job, params, per_scenario).violation;
    violation += q / (1.0 + q);
  }
  e.f = f;
  e.violation = violation;
  e.status = violation > 0 ? optim::EvalStatus::kInfeasible : optim::EvalStatus::kOk;
  return e;
}

TuningProblem::TuningProblem(TuningJob job) : job_(std::move(job)) {
  if (job_.scenarios.empty()) throw std::invalid_argument("job has no scenario");
  job_.objective.Validate();
  job_.space.Validate();
  for (const auto& s : job_.scenarios) prepared_.push_back(quadsim::Prepare(s));
}

optim::Evaluation TuningProblem::Evaluate(const optim::Vector& x) const { return EvaluateBatch({x}).front(); }

optim::Evaluation BenchSphere(const optim::Vector& x, const optim::Vector& lower, const optim::Vector& upper) {
  TUNER_CHECK(x.size() == lower.size() && x.size() == upper.size(), "a candidate has one value per free parameter");
  double f = 0;
  for (size_t i = 0; i < x.size(); ++i) {
    const double z = 2.0 * (x[i] - 0.5 * (lower[i] + upper[i])) / (upper[i] - lower[i]);
    f += z * z;
  }
  optim::Evaluation e;
  e.f = f;
  e.violation = 0;
  e.status = optim::EvalStatus::kOk;
  return e;
}

std::vector<optim::Evaluation> TuningProblem::EvaluateBatch(const std::vector<optim::Vector>& xs) const {
  if (job_.bench_sleep_ms) {
    // Candidate i is done at t0 + (i + 1) x the cost: a deadline per candidate rather than one
    // sleep per candidate, so that the scheduler's lateness does not add up along a request.
    const auto t0 = std::chrono::steady_clock::now();
    const std::chrono::duration<double, std::milli> cost(*job_.bench_sleep_ms);
    const optim::Vector lo = job_.space.FreeLower(), hi = job_.space.FreeUpper();
    std::vector<optim::Evaluation> out;
    out.reserve(xs.size());
    for (size_t i = 0; i < xs.size(); ++i) {
      out.push_back(BenchSphere(xs[i], lo, hi));
      std::this_thread::sleep_until(t0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                             cost * static_cast<double>(i + 1)));
    }
    return out;
  }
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
