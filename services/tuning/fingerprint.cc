#include "tuning/fingerprint.h"

#include <cmath>
#include <tuple>

#include <cstdint>
#include <cstdio>
#include <cstring>

namespace tuning {
namespace {

// Raised when a change to scoring is meant to give other results.
constexpr int kScoringRevision = 1;

// FNV-1a, 64 bits: not cryptographic (a fingerprint guards against mistakes, not against an
// attacker; workers are authenticated by DDS Security), but stable across builds and hosts.
class Hasher {
 public:
  void Bytes(const void* p, size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (size_t i = 0; i < n; ++i) {
      h_ ^= b[i];
      h_ *= 0x100000001b3ULL;
    }
  }
  void D(double v) {
    uint64_t u;
    std::memcpy(&u, &v, sizeof u);
    I(u);
  }
  void I(uint64_t v) {
    unsigned char b[8];
    for (int i = 0; i < 8; ++i) b[i] = static_cast<unsigned char>(v >> (8 * i));  // byte order fixed
    Bytes(b, 8);
  }
  void S(const std::string& s) {
    I(s.size());
    Bytes(s.data(), s.size());
  }
  std::string Hex() const {
    char buf[17];
    std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h_));
    return buf;
  }

 private:
  uint64_t h_ = 0xcbf29ce484222325ULL;
};

void HashAxis(Hasher& h, const quadsim::AxisReference& a) {
  h.I(a.terms.size());
  for (const auto& t : a.terms) {
    h.I(static_cast<uint64_t>(t.kind));
    h.D(t.amplitude);
    h.D(t.t0_s);
    h.D(t.omega_rad_s);
    h.D(t.phase_rad);
  }
  h.I(a.waypoints.size());
  for (const auto& w : a.waypoints) {
    h.D(w.t_s);
    h.D(w.value);
  }
}

void HashScenario(Hasher& h, const quadsim::Scenario& s) {
  h.S(s.name);
  for (const auto& a : s.trajectory.axis) HashAxis(h, a);
  h.D(s.t_final_s);
  h.D(s.dt_s);
  h.I(s.wind.size());
  for (const auto& w : s.wind) {
    h.D(w.start_s);
    h.D(w.duration_s);
    for (double v : w.force_W) h.D(v);
    for (double v : w.torque_B) h.D(v);
  }
  h.D(s.noise.position_m);
  h.D(s.noise.velocity_m_s);
  h.D(s.noise.angle_rad);
  h.D(s.noise.rate_rad_s);
  h.I(s.noise.seed);
  const quadsim::PlantParams& p = s.plant;
  for (double v : {p.mass_kg, p.arm_m, p.thrust_coeff, p.drag_coeff, p.ixx, p.iyy, p.izz, p.rotor_inertia, p.drag_x,
                   p.drag_y, p.drag_z, p.gravity, p.rotor_speed_max}) {
    h.D(v);
  }
  h.D(s.controller.tilt_max_rad);
  for (double v : s.controller.integral_max) h.D(v);
  h.I(static_cast<uint64_t>(s.controller.control_divider));
  h.I(static_cast<uint64_t>(s.controller.anti_windup));
  // Hashed only when it is not the default: every other job keeps the fingerprint it had before the
  // option existed, and a worker of a build without it, which would score a "model" job as
  // "reference", resolves such a job to another fingerprint and refuses it.
  if (s.controller.feedforward != quadsim::Feedforward::kReference) {
    h.S("feedforward");
    h.I(static_cast<uint64_t>(s.controller.feedforward));
  }
  // The controller's own model likewise: each field hashed only when it is set.
  const quadsim::ControllerModel& m = s.controller.model;
  const std::pair<const char*, const std::optional<double>*> model[] = {
      {"model.mass_kg", &m.mass_kg}, {"model.ixx", &m.ixx},       {"model.iyy", &m.iyy},      {"model.izz", &m.izz},
      {"model.drag_x", &m.drag_x},   {"model.drag_y", &m.drag_y}, {"model.drag_z", &m.drag_z},
      {"model.thrust_coeff", &m.thrust_coeff}};
  for (const auto& [name, v] : model) {
    if (!*v) continue;
    h.S(name);
    h.D(**v);
  }
  // The rotors' lag and idle speed and what the firmware sees: each hashed only when it is not
  // its default (0, off), for the same reason.
  const std::pair<const char*, double> dynamics[] = {{"plant.rotor_speed_min", p.rotor_speed_min},
                                                     {"plant.motor_tau_up_s", p.motor_tau_up_s},
                                                     {"plant.motor_tau_down_s", p.motor_tau_down_s},
                                                     {"delay_periods", static_cast<double>(s.controller.delay_periods)},
                                                     {"estimator_cutoff_hz", s.controller.estimator_cutoff_hz},
                                                     {"rate_cutoff_hz", s.controller.rate_cutoff_hz},
                                                     {"d_cutoff_hz", s.controller.d_cutoff_hz}};
  for (const auto& [name, v] : dynamics) {
    if (v == 0) continue;
    h.S(name);
    h.D(v);
  }
  // The rotor layout likewise: spec §2's "+" is not hashed.
  if (p.frame != quadsim::Frame::kPlus) {
    h.S("plant.frame");
    h.I(static_cast<uint64_t>(p.frame));
  }
  for (const quadsim::Rotor& r : p.rotors) {
    h.S("plant.rotor");
    for (double v : {r.x_m, r.y_m, r.thrust_coeff, r.torque_coeff, static_cast<double>(r.sign)}) h.D(v);
  }
  for (double v : s.weights.itae) h.D(v);
  h.D(s.weights.energy);
}

// The limits, the hover figures, then the penalties: the order the fingerprints of stored jobs
// were made in. A new row of FlightTerms() is hashed too, so it changes every job's fingerprint.
void HashObjective(Hasher& h, const ObjectiveSpec& o) {
  for (const FlightTerm& t : FlightTerms()) h.D(o.*t.limit);
  h.D(o.stability_margin_per_s);
  h.D(o.min_damping_ratio);
  for (const FlightTerm& t : FlightTerms()) h.D(o.*t.penalty);
  h.I(o.require_stable_hover ? 1 : 0);
  // The margin limits, each hashed only when set, so that every earlier job keeps its fingerprint.
  for (const auto& [name, v, off] : {std::tuple{"min_gain_margin_db", o.min_gain_margin_db, 0.0},
                                     {"min_phase_margin_deg", o.min_phase_margin_deg, 0.0},
                                     {"min_delay_margin_ms", o.min_delay_margin_ms, 0.0},
                                     {"min_disk_margin", o.min_disk_margin, 0.0},
                                     {"max_sensitivity_peak", o.max_sensitivity_peak, INFINITY}}) {
    if (v == off) continue;
    h.S(name);
    h.D(v);
  }
}

std::string ComputeBuildFingerprint() {
  TuningJob job;
  job.name = "canary";
  quadsim::Scenario s = quadsim::PresetScenario("helical");
  s.t_final_s = 2.0;
  job.scenarios = {s};
  const TuningProblem problem(job);
  const optim::Vector lo = problem.Lower(), hi = problem.Upper();
  std::vector<optim::Vector> xs(2, lo);
  for (size_t i = 0; i < lo.size(); ++i) {
    xs[0][i] = lo[i] + 0.5 * (hi[i] - lo[i]);
    xs[1][i] = lo[i] + 0.125 * (hi[i] - lo[i]);
  }
  Hasher h;
  h.I(kScoringRevision);
  for (const optim::Evaluation& e : problem.EvaluateBatch(xs)) {
    h.D(e.f);
    h.D(e.violation);
    h.I(static_cast<uint64_t>(e.status));
  }
  return "s" + std::to_string(kScoringRevision) + "-" + h.Hex();
}

}  // namespace

const std::string& BuildFingerprint() {
  static const std::string fp = ComputeBuildFingerprint();
  return fp;
}

std::string JobFingerprint(const TuningJob& job) {
  Hasher h;
  h.S(BuildFingerprint());
  h.I(job.scenarios.size());
  for (const auto& s : job.scenarios) HashScenario(h, s);
  h.I(job.scenario_weights.size());
  for (double w : job.scenario_weights) h.D(w);
  h.I(static_cast<uint64_t>(job.aggregate));
  h.I(static_cast<uint64_t>(job.worst_k));
  h.S(job.objective.preset);
  HashObjective(h, job.objective);
  // With the controller slower than the integration step the hover linearisation holds half a
  // control period of delay for the zero-order hold (stability/closed_loop.h): a scoring change
  // for such jobs under limits on the hover, hashed so that a build without it refuses them.
  if (job.objective.require_stable_hover || job.objective.HasMarginLimits()) {
    for (const auto& s : job.scenarios) {
      if (s.controller.control_divider > 1) {
        h.S("hold-in-linearisation");
        break;
      }
    }
  }
  h.I(job.require_certificate ? 1 : 0);
  // The tuning space through what it does: its free names and bounds, and the full vectors its
  // bounds expand to (which carries every fixed value).
  const quadsim::TuningSpace& sp = job.space;
  for (const auto& n : sp.FreeNames()) h.S(n);
  for (const auto& bound : {sp.FreeLower(), sp.FreeUpper()}) {
    for (double v : bound) h.D(v);
    for (double v : sp.Expand(bound)) h.D(v);
  }
  // The benchmark kind scores by another function. Hashed only when set, so that every other
  // job keeps the fingerprint it had before the kind existed (workers of earlier builds still
  // agree on them, and disagree on a benchmark job, which they would simulate).
  // Groups of drawn plants (their scenarios are hashed above, draw by draw) combine by their own
  // rule: hashed when there are any.
  for (const DrawGroup& g : job.groups) {
    h.S("draw-group");
    h.I(static_cast<uint64_t>(g.first));
    h.I(static_cast<uint64_t>(g.count));
    h.I(static_cast<uint64_t>(g.aggregate));
    h.D(g.cvar_alpha);
  }
  if (job.bench_sleep_ms) {
    h.S("bench-sleep");
    h.D(*job.bench_sleep_ms);
  }
  return h.Hex();
}

}  // namespace tuning
