#include "quadsim/scenario.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <sstream>
#include <stdexcept>

#include "quadsim/detmath.h"
#include "quadsim/validate.h"

namespace quadsim {
namespace {


// A uniform double in (0, 1] from the top 53 bits: portable, unlike std::uniform_real_distribution.
double Uniform01(std::mt19937_64& rng) {
  return (static_cast<double>(rng() >> 11) + 1.0) * (1.0 / 9007199254740992.0);
}

}  // namespace

int Scenario::NumSteps() const { return static_cast<int>(std::llround(t_final_s / dt_s)); }

void Scenario::Validate() const {
  if (!std::isfinite(dt_s) || !(dt_s > 0)) FailField("scenario.dt_s", "must be positive", dt_s);
  if (!std::isfinite(t_final_s) || !(t_final_s > 0)) {
    FailField("scenario.t_final_s", "must be positive", t_final_s);
  }
  if (t_final_s / dt_s > 5e7) {
    FailField("scenario.t_final_s", "needs more than 5e7 steps at this dt_s; shorten it", t_final_s);
  }
  if (NumSteps() < 1) FailField("scenario.t_final_s", "must be at least one step dt_s", t_final_s);
  trajectory.Validate();
  plant.Validate();
  controller.Validate();
  controller.ValidateRates(dt_s * controller.control_divider);
  for (size_t i = 0; i < wind.size(); ++i) {
    const std::string f = "scenario.wind[" + std::to_string(i) + "]";
    if (!std::isfinite(wind[i].start_s)) FailField(f + ".start_s", "must be finite", wind[i].start_s);
    if (!std::isfinite(wind[i].duration_s) || wind[i].duration_s < 0) {
      FailField(f + ".duration_s", "must be >= 0", wind[i].duration_s);
    }
    for (int k = 0; k < 3; ++k) {
      if (!std::isfinite(wind[i].force_W[k])) FailField(f + ".force_W", "must be finite", wind[i].force_W[k]);
      if (!std::isfinite(wind[i].torque_B[k])) FailField(f + ".torque_B", "must be finite", wind[i].torque_B[k]);
    }
  }
  if (wind.size() > 30000) FailField("scenario.wind", "has too many pulses", static_cast<double>(wind.size()));
  const double sigmas[4] = {noise.position_m, noise.velocity_m_s, noise.angle_rad, noise.rate_rad_s};
  const char* names[4] = {"position_m", "velocity_m_s", "angle_rad", "rate_rad_s"};
  for (int i = 0; i < 4; ++i) {
    if (!std::isfinite(sigmas[i]) || sigmas[i] < 0) {
      FailField(std::string("scenario.noise.") + names[i], "must be >= 0", sigmas[i]);
    }
  }
  for (int i = 0; i < 6; ++i) {
    if (!std::isfinite(weights.itae[i]) || weights.itae[i] < 0) {
      FailField("scenario.weights.itae[" + std::to_string(i) + "]", "must be >= 0", weights.itae[i]);
    }
  }
  if (!std::isfinite(weights.energy) || weights.energy < 0) {
    FailField("scenario.weights.energy", "must be >= 0", weights.energy);
  }
}

Scenario PresetScenario(const std::string& name) {
  Scenario s;
  s.name = name;
  if (name == "null") {
    s.t_final_s = s.dt_s;
    return s;
  }
  s.trajectory = PresetTrajectory(name);  // throws for an unknown name
  return s;
}

std::vector<WindPulse> PaperWindPulses() {
  WindPulse a, b;
  a.start_s = 30.0;
  a.duration_s = 1.0;
  a.force_W = {1.0, 0.0, 0.0};
  b.start_s = 80.0;
  b.duration_s = 1.0;
  b.force_W = {0.0, 1.0, 0.0};
  return {a, b};
}

NoiseSpec PaperNoise(std::uint64_t seed) {
  NoiseSpec n;
  n.position_m = 0.01;
  n.velocity_m_s = 0.01;
  n.angle_rad = 0.001;
  n.rate_rad_s = 0.001;
  n.seed = seed;
  return n;
}

ControlSetpoint ReferenceAt(const Trajectory& trajectory, double t) {
  ControlSetpoint r;
  for (int a = 0; a < 3; ++a) {
    trajectory.axis[a].Eval(t, &r.pos[a], &r.vel[a], &r.acc[a]);
    trajectory.axis[a].EvalHigher(t, &r.jerk[a], &r.snap[a]);
  }
  trajectory.axis[kAxisYaw].Eval(t, &r.yaw, &r.yaw_rate, &r.yaw_acc);
  return r;
}

std::shared_ptr<const PreparedScenario> Prepare(const Scenario& scenario) {
  scenario.Validate();
  auto out = std::make_shared<PreparedScenario>();
  out->scenario = scenario;
  const int n = scenario.NumSteps();
  out->num_steps = n;
  out->ref.resize(n);
  out->wind_index.assign(n, -1);
  for (int k = 0; k < n; ++k) {
    const double t = k * scenario.dt_s;
    out->ref[k] = ReferenceAt(scenario.trajectory, t);
    // The last pulse that covers t wins where pulses overlap.
    for (size_t i = 0; i < scenario.wind.size(); ++i) {
      const WindPulse& w = scenario.wind[i];
      if (t >= w.start_s && t < w.start_s + w.duration_s) out->wind_index[k] = static_cast<std::int16_t>(i);
    }
  }
  for (int axis = 0; axis < 3; ++axis) {
    const AxisReference& ar = scenario.trajectory.axis[axis];
    if (!ar.IsStepSignal()) continue;
    const std::vector<double> times = ar.StepTimes();
    const double dt = scenario.dt_s;
    for (size_t s = 0; s < times.size(); ++s) {
      PreparedScenario::StepSegment seg;
      seg.axis = axis;
      // A segment ends at the next step or at the end of the flight, whichever comes first.
      const double t0 = times[s];
      const double t1 = s + 1 < times.size() ? std::min(times[s + 1], scenario.t_final_s) : scenario.t_final_s;
      seg.k0 = StepIndex(t0, dt, n);
      seg.k1 = StepIndex(t1, dt, n);
      if (seg.k0 >= seg.k1) continue;
      seg.t0_s = t0;
      seg.t1_s = t1;
      double from = 0, v, a;
      if (t0 > 0) ar.Eval(t0 - 0.5 * dt, &from, &v, &a);  // the vehicle starts at rest at the origin
      ar.Eval(t0, &seg.to, &v, &a);
      seg.delta = seg.to - from;
      if (seg.delta != 0) out->segments[axis].push_back(seg);
    }
  }
  if (scenario.noise.Enabled()) {
    // Box-Muller on the deterministic log/sin/cos: the same sequence on every worker.
    const int updates = (n + scenario.controller.control_divider - 1) / scenario.controller.control_divider;
    out->noise.resize(static_cast<size_t>(updates) * 12);
    std::mt19937_64 rng(scenario.noise.seed);
    const double sigma[4] = {scenario.noise.position_m, scenario.noise.velocity_m_s,
                             scenario.noise.angle_rad, scenario.noise.rate_rad_s};
    for (size_t i = 0; i < out->noise.size(); i += 2) {
      const double u1 = Uniform01(rng), u2 = Uniform01(rng);
      const double rad = __builtin_sqrt(-2.0 * detmath::Log(u1));
      double s, c;
      detmath::SinCos(6.283185307179586 * u2, &s, &c);
      out->noise[i] = rad * c * sigma[(i % 12) / 3];
      out->noise[i + 1] = rad * s * sigma[((i + 1) % 12) / 3];
    }
  }
  return out;
}

}  // namespace quadsim
