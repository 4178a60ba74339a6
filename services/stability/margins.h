// Classical margins of the cascade at the plant input, from the hover linearisation (Eigen).
//
// Each loop is broken, one at a time, where the controller's command enters the plant: the thrust
// and the three body torques (before the mixer, which at hover passes them unchanged). With the
// loop broken at input u, the closed loop's other channels stay closed; the linearisation at the
// hover trim gives x' = A x + B v, y = C x (v: what the plant receives on u, y: what the
// controller commands on u), and the return ratio L(s) = -C (sI - A)^-1 B, so that the loop closed
// again (v = y) has 1 + L(s) = 0 as its characteristic equation.
//
//  - Gain margins: how far the loop's gain may be scaled, up and down, before the closed loop
//    A + k B C loses stability; found on the eigenvalues of A + k B C (exact for any open loop),
//    in dB (20 log10 k).
//  - Phase margin: at each gain crossover (|L(jw)| = 1), 180 deg minus |arg L|; the smallest.
//  - Delay margin: a pure delay tau multiplies L by exp(-j w tau), so the loop survives a delay
//    below min over crossovers of (the lag that turns L(j w_c) onto -1, in rad) / w_c, the lag
//    being the phase margin when arg L < 0. Exact in the frequency domain, no Pade approximant.
//  - Sensitivity peak Ms = max |S(jw)|, S = 1 / (1 + L).
//  - Symmetric disk margin alpha = 1 / max |S(jw) - 1/2| (Seiler, Packard and Gahinet, "An
//    introduction to disk margins", IEEE Control Systems 2020, sigma = 0): the loop tolerates any
//    simultaneous gain and phase change f in the disk |(f - 1) / (f + 1)| < alpha / 2, that is gains
//    in [(2 - alpha) / (2 + alpha), (2 + alpha) / (2 - alpha)] with no phase change, or phases of
//    +-2 atan(alpha / 2) at unit gain.
// The frequency responses are evaluated on a logarithmic grid and each crossing refined by
// bisection; docs/model.md defines every figure as computed here.
#pragma once

#include <array>
#include <string>

#include "quadsim/evaluate.h"
#include "quadsim/scenario.h"

namespace stability {

enum class PlantInput { kThrust = 0, kTorqueX, kTorqueY, kTorqueZ };
constexpr int kNumPlantInputs = 4;
const char* PlantInputName(PlantInput u);  // "thrust", "roll torque", "pitch torque", "yaw torque"

struct LoopMargins {
  PlantInput input = PlantInput::kThrust;
  // The loop gain may grow by this factor (and shrink to 1 / gain_margin_down) before the closed
  // loop is unstable; +infinity: never, within a factor of 1e6. Both >= 1 when the loop is stable.
  double gain_margin_up = INFINITY, gain_margin_down = INFINITY;
  double gain_margin_up_db() const;    // 20 log10(gain_margin_up)
  double gain_margin_down_db() const;  // 20 log10(gain_margin_down): how many dB it may lose
  double phase_margin_deg = INFINITY;  // +infinity: |L| never crosses 1
  double crossover_rad_s = 0;          // of the smallest phase margin (0: none)
  double delay_margin_s = INFINITY;
  double sensitivity_peak = 1;             // Ms
  double sensitivity_peak_rad_s = 0;       // where
  double disk_margin = INFINITY;           // symmetric alpha
  double disk_gain_low = 0, disk_gain_high = INFINITY;  // its gain equivalents
  double disk_phase_deg = 90;                           // its phase equivalent, +-
  bool closed_loop_stable = false;  // the loop closed as it is (k = 1)
};

struct MarginOptions {
  double w_min_rad_s = 1e-3, w_max_rad_s = 1e3;
  int grid_points = 3000;
  double jacobian_step = 1e-6;
};

// The margins of the four loops at the plant input, at the hover trim of `scenario`'s plant and
// controller (quadsim::ControllerOptions::model included).
std::array<LoopMargins, kNumPlantInputs> PlantInputMargins(const quadsim::Scenario& scenario,
                                                          const quadsim::Params& params,
                                                          const MarginOptions& options = {});

}  // namespace stability
