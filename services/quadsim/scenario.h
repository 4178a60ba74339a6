// A scenario (spec §3, §5, §6): trajectory, horizon and step, disturbances, measurement noise,
// plant parameters, controller options and objective weights. Everything a worker needs to score
// a parameter vector, and nothing about the optimiser.
#pragma once

#include <array>
#include <cstdint>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "quadsim/controller.h"
#include "quadsim/plant.h"
#include "quadsim/trajectory.h"

namespace quadsim {

struct WindPulse {
  double start_s = 0;
  double duration_s = 0;
  std::array<double, 3> force_W{};   // [N], inertial frame
  std::array<double, 3> torque_B{};  // [N m], body frame
};

// Zero-mean Gaussian noise on what the controller measures; the objective uses the true state.
struct NoiseSpec {
  double position_m = 0;
  double velocity_m_s = 0;
  double angle_rad = 0;
  double rate_rad_s = 0;
  std::uint64_t seed = 1;
  bool Enabled() const {
    return position_m > 0 || velocity_m_s > 0 || angle_rad > 0 || rate_rad_s > 0;
  }
};

// OPI f = sum_c w_c ITAE_c + w_E E (spec §6). Attitude weights are 0 by default (eq. 29 uses the
// position errors only).
struct ObjectiveWeights {
  std::array<double, 6> itae{1, 1, 1, 0, 0, 0};  // x, y, z, phi, theta, psi
  double energy = 0;
};

struct Scenario {
  std::string name = "custom";
  Trajectory trajectory;
  double t_final_s = 100.0;
  double dt_s = 1e-3;
  std::vector<WindPulse> wind;
  NoiseSpec noise;
  PlantParams plant;
  ControllerOptions controller;
  ObjectiveWeights weights;

  // Throws std::invalid_argument naming the field and the value.
  void Validate() const;
  int NumSteps() const;
};

// A preset case with no disturbance: "helical", "circular", "square"; and "null", a zero-length
// scenario (t_f = one step) whose evaluation costs next to nothing, for measuring coordination.
Scenario PresetScenario(const std::string& name);
// The paper's disturbance preset (Fig. 9): 1 N along x for 1 s at t = 30 s, 1 N along y at 80 s.
std::vector<WindPulse> PaperWindPulses();
// The paper's noise preset (spec §3).
NoiseSpec PaperNoise(std::uint64_t seed);

// What the controller follows at t: the reference's position and derivatives, and yaw with its
// rate and acceleration.
ControlSetpoint ReferenceAt(const Trajectory& trajectory, double t);

// The per-step tables that every candidate of a scenario shares: reference, feed-forward, wind
// and the noise sequence (common random numbers). Immutable once built; share it between threads.
struct PreparedScenario {
  Scenario scenario;
  int num_steps = 0;
  using RefRow = ControlSetpoint;
  std::vector<RefRow> ref;       // per integration step
  std::vector<double> noise;     // 12 per control update (empty when noise is off)
  std::vector<std::int16_t> wind_index;  // per step: active pulse, or -1
  // The step segments of the piecewise-constant position axes (the Table 3 segments), in time
  // order per axis: the kernel tracks their overshoot and settling for the objective's limits.
  struct StepSegment {
    int axis = 0;
    int k0 = 0, k1 = 0;  // steps [k0, k1)
    double t0_s = 0, t1_s = 0;
    double to = 0, delta = 0;  // target and signed step height
  };
  std::vector<StepSegment> segments[3];
};

std::shared_ptr<const PreparedScenario> Prepare(const Scenario& scenario);

// The integration step at time t, within [0, n]: a step term may lie before the start or far
// beyond the end (t / dt past any int), and both ends of a segment are found with this.
inline int StepIndex(double t, double dt, int n) {
  const double k = std::round(t / dt);
  return k <= 0 ? 0 : k >= n ? n : static_cast<int>(k);
}

}  // namespace quadsim
