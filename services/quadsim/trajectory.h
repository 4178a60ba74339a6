// Reference trajectories (spec §5): per axis either a sum of analytic terms or a waypoint table.
// The reference supplies position, rate and acceleration; the rate and acceleration are the
// analytic feed-forward of eq. 31 (steps contribute none).
#pragma once

#include <string>
#include <vector>

namespace quadsim {

struct TrajectoryTerm {
  enum class Kind { kConstant, kStep, kRamp, kSine, kCosine };
  Kind kind = Kind::kConstant;
  double amplitude = 0;   // constant value, step height, ramp slope [per s], or sine amplitude
  double t0_s = 0;        // step and ramp start
  double omega_rad_s = 0; // sine / cosine angular frequency
  double phase_rad = 0;   // sine / cosine phase
};

struct Waypoint {
  double t_s = 0;
  double value = 0;
};

// One axis: the sum of `terms`, or, when `waypoints` is not empty, linear interpolation through
// them (held constant outside the table; the segment slope is the rate feed-forward).
struct AxisReference {
  std::vector<TrajectoryTerm> terms;
  std::vector<Waypoint> waypoints;

  void Validate(const std::string& field) const;
  void Eval(double t, double* pos, double* vel, double* acc) const;
  // The third and fourth derivatives (zero for every term but sine and cosine; waypoints and
  // ramps have none between their corners), which the model feed-forward reads.
  void EvalHigher(double t, double* jerk, double* snap) const;
  // True when the axis is piecewise constant (constants and steps only): the axes whose step
  // segments get the Table 3 time-domain metrics.
  bool IsStepSignal() const;
  // The times at which a step of this axis switches, sorted and de-duplicated.
  std::vector<double> StepTimes() const;
};

enum Axis { kAxisX = 0, kAxisY, kAxisZ, kAxisYaw };

struct Trajectory {
  AxisReference axis[4];  // x, y, z, yaw (spec §4: psi_ref from the trajectory, default 0)
  void Validate() const;
};

// The paper's cases (spec §5): "helical" (Case 1), "circular" (Case 2), "square" (Case 3).
// Throws std::invalid_argument for another name.
Trajectory PresetTrajectory(const std::string& name);
std::vector<std::string> PresetTrajectoryNames();

}  // namespace quadsim
