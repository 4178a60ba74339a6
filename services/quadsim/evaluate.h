// Closed-loop evaluation: simulate a scenario under the cascaded NLPID controller for one or
// many parameter vectors, and score them (spec §6).
//
// EvaluateBatch is the unit a worker receives. It simulates candidates eight (AVX-512) or four
// (AVX2) at a time in lockstep so that exp, sin and cos vectorise across them; every lane performs
// exactly the operations a lone candidate would, so each result is bit-identical to EvaluateOne
// and does not depend on the batch, the lane, the thread or the CPU (the widest build of the
// kernel that the CPU runs is chosen at run time, and every build computes the same bits).
#pragma once

#include <array>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "quadsim/controller.h"
#include "quadsim/scenario.h"
#include "quadsim/tuning_space.h"

namespace quadsim {

using Params = std::array<double, kNumParams>;

enum class SimStatus { kOk = 0, kDiverged = 1 };
const char* SimStatusName(SimStatus s);

enum class DivergenceCause { kNone = 0, kNonFinite, kTilt, kPositionError };
const char* DivergenceCauseName(DivergenceCause c);

struct Metrics {
  SimStatus status = SimStatus::kOk;
  DivergenceCause cause = DivergenceCause::kNone;
  double t_end_s = 0;   // t_f, or t_div when diverged
  std::array<double, 6> itae{};     // x, y, z, phi, theta, psi (attitude against its setpoint)
  double energy = 0;                // E = int sum_i (W_i^2 / W_hover^2 - 1)^2 dt
  double opi = 0;                   // sum w_c ITAE_c + w_E E over [0, t_end]
  double f = 0;                     // objective: opi, plus 1e6 (t_f - t_div) / t_f when diverged
  double fitness = 0;               // eq. 30
  std::array<double, 3> rms_error{};  // position, over [0, t_end]
  std::array<double, 3> max_error{};
  double saturation_fraction = 0;   // fraction of steps with a clamped rotor
  // Transient quality over the step segments of piecewise-constant position axes (Table 3's
  // segments; 0 when there is none): the worst overshoot, and the worst settling time into the
  // 2 % band, a segment that ends outside the band counting its whole length.
  double max_overshoot_pct = 0;
  double max_settling_s = 0;
  double peak_tilt_rad = 0;  // max over time of max(|phi|, |theta|)
};

// Table 3 metrics of one step segment of one axis.
struct StepSegmentMetrics {
  int axis = 0;
  double t_start_s = 0, t_end_s = 0;
  double from = 0, to = 0;
  double rise_time_s = -1;      // 10 % -> 90 %; -1 when never reached
  double settling_time_s = -1;  // after t_start, last exit from the 2 % band; -1 if never settled
  double overshoot_pct = 0;
  double max = 0, min = 0;
};

// One row per integration step, for plots and CSV.
struct TraceRow {
  double t;
  double ref[4];        // x, y, z, yaw
  double state[12];
  double cmd[4];        // ft, tau_x, tau_y, tau_z applied (after saturation)
  double rotor[kMaxRotors];  // Omega_i (0 beyond the plant's rotors)
  double demand[4];     // ft, tau_x, tau_y, tau_z the controller asked for (before the mixer)
  double att_ref[3];    // phi_ref, theta_ref, psi_ref in force over the step
};

struct DetailedResult {
  Metrics metrics;
  std::array<ChannelCertificate, kNumChannels> certificate{};
  std::vector<StepSegmentMetrics> steps;
  std::vector<TraceRow> trace;  // filled when requested
};

std::vector<Metrics> EvaluateBatch(const PreparedScenario& scenario, const std::vector<Params>& params);
Metrics EvaluateOne(const PreparedScenario& scenario, const Params& params);
DetailedResult EvaluateDetailed(const PreparedScenario& scenario, const Params& params,
                                bool keep_trace);

// The scalar build of the kernel (one candidate per pass), kept as the reference that the batch
// kernel is tested and benchmarked against.
Metrics EvaluateScalar(const PreparedScenario& scenario, const Params& params);
// Which build of the lockstep kernel runs on this CPU: "avx512", "avx2" or "baseline".
const char* KernelVariant();
// Runs the batch through a chosen build, "baseline", "avx2" or "avx512" (for tests and benchmarks
// that compare builds); throws std::invalid_argument for an unknown name or one this CPU lacks.
std::vector<Metrics> EvaluateBatchWith(const char* variant, const PreparedScenario& scenario,
                                       const std::vector<Params>& params);

// Table 3's metrics of one step from `from` to `to` at t_start_s, measured on the samples y[k] at
// times t[k] of its segment (sampled every dt): the 10-90 % rise time, the settling time into the
// 2 % band (-1 when the last sample is outside it) and the overshoot.
StepSegmentMetrics MeasureStep(double t_start_s, const std::vector<double>& t, const std::vector<double>& y,
                               double from, double to, double dt);

// The closed loop flown one integration step at a time through the scalar controller
// (ControllerStep every options.control_divider steps, the mixer, RK4 with zero-order hold), from
// `initial` (default: rest at the origin), without wind or noise: `setpoint(t)` is what the controller follows and
// `visit(t, x, controller)` sees the state before each step. The lockstep kernel runs the same
// arithmetic; this is for analyses that need the controller's own state (integrators) along a
// flight. Returns false, and stops, when the state stops being finite.
bool FlyScalar(const Params& params, const PlantParams& plant, const ControllerOptions& options, double dt_s,
               int steps, const std::function<ControlSetpoint(double)>& setpoint,
               const std::function<void(double, const State&, const ControllerState&)>& visit,
               const State& initial = State{});

// The attitude loop's own step response (Table 3's phi, theta and psi rows): the vehicle hovers at
// the origin and one angle's setpoint steps by height_rad at t = 0 (angle 0 phi, 1 theta, 2 psi).
// The cascade of the simulation runs unchanged with the x and y channels' gains set to zero, and
// the tilt step is commanded through the acceleration feed-forward that the small-angle inversion
// turns into it (theta_ref = a_x / g, phi_ref = -a_y / g at psi = 0), so what is measured is the
// inner loop and the z loop that holds the height, integrated by the same RK4 and mixer.
// height_rad must lie within +-tilt_max for phi and theta. A response that diverges has rise and
// settling -1 and overshoot NaN.
StepSegmentMetrics AttitudeStep(const Params& params, const PlantParams& plant, const ControllerOptions& options,
                                int angle, double height_rad, double duration_s = 10.0, double dt_s = 1e-3);

std::vector<StepSegmentMetrics> StepMetrics(const PreparedScenario& scenario,
                                            const std::vector<TraceRow>& trace);

}  // namespace quadsim
