#include "quadsim/trajectory.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "quadsim/detmath.h"
#include "quadsim/validate.h"

namespace quadsim {
namespace {


void RequireFinite(const std::string& field, double v) {
  if (!std::isfinite(v)) FailField(field, "must be finite", v);
}

constexpr double kPi = 3.14159265358979323846;

}  // namespace

void AxisReference::Validate(const std::string& field) const {
  for (size_t i = 0; i < terms.size(); ++i) {
    const std::string f = field + ".term[" + std::to_string(i) + "]";
    RequireFinite(f + ".amplitude", terms[i].amplitude);
    RequireFinite(f + ".t0_s", terms[i].t0_s);
    RequireFinite(f + ".omega_rad_s", terms[i].omega_rad_s);
    RequireFinite(f + ".phase_rad", terms[i].phase_rad);
  }
  for (size_t i = 0; i < waypoints.size(); ++i) {
    const std::string f = field + ".waypoint[" + std::to_string(i) + "]";
    RequireFinite(f + ".t_s", waypoints[i].t_s);
    RequireFinite(f + ".value", waypoints[i].value);
    if (i > 0 && !(waypoints[i].t_s > waypoints[i - 1].t_s)) {
      FailField(f + ".t_s", "must be later than the previous waypoint's " +
                           std::to_string(waypoints[i - 1].t_s),
           waypoints[i].t_s);
    }
  }
  if (!terms.empty() && !waypoints.empty()) {
    throw std::invalid_argument(field + " has both terms and waypoints; give one or the other");
  }
}

// Every worker prepares the reference table itself, so it uses the deterministic functions too:
// a different libm on another CPU must not change the reference a candidate is scored against.
void AxisReference::Eval(double t, double* pos, double* vel, double* acc) const {
  double p = 0, v = 0, a = 0;
  if (!waypoints.empty()) {
    if (t <= waypoints.front().t_s) {
      p = waypoints.front().value;
    } else if (t >= waypoints.back().t_s) {
      p = waypoints.back().value;
    } else {
      auto it = std::upper_bound(waypoints.begin(), waypoints.end(), t,
                                 [](double tt, const Waypoint& w) { return tt < w.t_s; });
      const Waypoint& w1 = *it;
      const Waypoint& w0 = *(it - 1);
      const double slope = (w1.value - w0.value) / (w1.t_s - w0.t_s);
      p = w0.value + slope * (t - w0.t_s);
      v = slope;
    }
  }
  for (const TrajectoryTerm& term : terms) {
    switch (term.kind) {
      case TrajectoryTerm::Kind::kConstant:
        p += term.amplitude;
        break;
      case TrajectoryTerm::Kind::kStep:
        if (t >= term.t0_s) p += term.amplitude;
        break;
      case TrajectoryTerm::Kind::kRamp:
        if (t >= term.t0_s) {
          p += term.amplitude * (t - term.t0_s);
          v += term.amplitude;
        }
        break;
      case TrajectoryTerm::Kind::kSine: {
        double sn, cs;
        detmath::SinCos(term.omega_rad_s * t + term.phase_rad, &sn, &cs);
        p += term.amplitude * sn;
        v += term.amplitude * term.omega_rad_s * cs;
        a -= term.amplitude * term.omega_rad_s * term.omega_rad_s * sn;
        break;
      }
      case TrajectoryTerm::Kind::kCosine: {
        double sn, cs;
        detmath::SinCos(term.omega_rad_s * t + term.phase_rad, &sn, &cs);
        p += term.amplitude * cs;
        v -= term.amplitude * term.omega_rad_s * sn;
        a -= term.amplitude * term.omega_rad_s * term.omega_rad_s * cs;
        break;
      }
    }
  }
  *pos = p;
  *vel = v;
  *acc = a;
}

void AxisReference::EvalHigher(double t, double* jerk, double* snap) const {
  double j = 0, s = 0;
  for (const TrajectoryTerm& term : terms) {
    if (term.kind != TrajectoryTerm::Kind::kSine && term.kind != TrajectoryTerm::Kind::kCosine) continue;
    double sn, cs;
    detmath::SinCos(term.omega_rad_s * t + term.phase_rad, &sn, &cs);
    const double w3 = term.amplitude * term.omega_rad_s * term.omega_rad_s * term.omega_rad_s;
    if (term.kind == TrajectoryTerm::Kind::kSine) {
      j -= w3 * cs;
      s += w3 * term.omega_rad_s * sn;
    } else {
      j += w3 * sn;
      s += w3 * term.omega_rad_s * cs;
    }
  }
  *jerk = j;
  *snap = s;
}

bool AxisReference::IsStepSignal() const {
  if (!waypoints.empty()) return false;
  bool has_step = false;
  for (const TrajectoryTerm& term : terms) {
    if (term.kind == TrajectoryTerm::Kind::kStep) {
      has_step = true;
    } else if (term.kind != TrajectoryTerm::Kind::kConstant) {
      return false;
    }
  }
  return has_step;
}

std::vector<double> AxisReference::StepTimes() const {
  std::vector<double> times;
  for (const TrajectoryTerm& term : terms) {
    if (term.kind == TrajectoryTerm::Kind::kStep) times.push_back(term.t0_s);
  }
  std::sort(times.begin(), times.end());
  times.erase(std::unique(times.begin(), times.end()), times.end());
  return times;
}

void Trajectory::Validate() const {
  static const char* kNames[4] = {"trajectory.x", "trajectory.y", "trajectory.z", "trajectory.yaw"};
  for (int i = 0; i < 4; ++i) axis[i].Validate(kNames[i]);
}

Trajectory PresetTrajectory(const std::string& name) {
  using K = TrajectoryTerm::Kind;
  const double w = 0.1 * kPi;
  Trajectory tr;
  auto step = [](double height, double t0) { return TrajectoryTerm{K::kStep, height, t0, 0, 0}; };
  if (name == "helical") {
    tr.axis[kAxisX].terms = {step(1.0, 0.0)};
    tr.axis[kAxisY].terms = {TrajectoryTerm{K::kCosine, 1.0, 0, w, 0}};
    tr.axis[kAxisZ].terms = {TrajectoryTerm{K::kSine, 1.0, 0, w, 0}};
  } else if (name == "circular") {
    tr.axis[kAxisX].terms = {TrajectoryTerm{K::kRamp, 0.2, 0.0, 0, 0}};
    tr.axis[kAxisY].terms = {TrajectoryTerm{K::kCosine, 1.0, 0, w, 0}};
    tr.axis[kAxisZ].terms = {TrajectoryTerm{K::kSine, 1.0, 0, w, 0}};
  } else if (name == "square") {
    tr.axis[kAxisX].terms = {step(1.0, 30.0), step(-1.0, 70.0)};
    tr.axis[kAxisY].terms = {step(1.0, 10.0), step(-1.0, 50.0)};
    tr.axis[kAxisZ].terms = {step(1.0, 0.0)};
  } else {
    throw std::invalid_argument("trajectory preset '" + name +
                                "' is unknown; expected one of helical, circular, square");
  }
  return tr;
}

std::vector<std::string> PresetTrajectoryNames() { return {"helical", "circular", "square"}; }

}  // namespace quadsim
