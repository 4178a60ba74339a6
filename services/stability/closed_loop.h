// The closed loop as the linearisations see it (stability.cc, margins.cc): the 12 plant states and
// the acting integrators, and, when the scenario flies them, the linear dynamics between the
// controller and the plant (docs/model.md "Rotors, sensors and firmware"):
//  - the rotors' lag as a first-order lag of each commanded thrust and torque, with the mean of
//    the time constants up and down (a small oscillation about hover spends half its time each
//    way; a rotor lag is the same for all of them, so the wrench lags as each rotor does);
//  - the measurement delay, plus half a control period for the zero-order hold when the controller
//    runs slower than the integration step, as a cascade of kDelaySections first-order all-pass
//    sections (1 - s a) / (1 + s a), a = delay / (2 kDelaySections), per measured state: the
//    phase is -2 kDelaySections atan(w delay / 2 kDelaySections), within 0.52 % of the exact
//    -w delay for w delay <= 1 and the gain exactly 1;
//  - the estimator's and the gyro's first-order low-passes, 1 / (1 + s / (2 pi f_c)), on the
//    states they filter, and the D-term low-pass on the velocity and the body rates, the only
//    measurements the D terms read (at hover the error rates are -v and -w).
// With none of them flown the state is (x, integrators) and the field is the spec's, operation for
// operation.
#pragma once

#include <Eigen/Dense>

#include <array>
#include <string>
#include <vector>

#include "quadsim/evaluate.h"
#include "quadsim/scenario.h"

namespace stability {

constexpr int kDelaySections = 4;

class ClosedLoop {
 public:
  ClosedLoop(const quadsim::Scenario& scenario, const quadsim::Params& params, const quadsim::ControlSetpoint& setpoint);

  int size() const { return size_; }
  const std::vector<int>& integrators() const { return integ_channels_; }
  // The state at a plant state and integrators that the chain has held for long: every delay and
  // filter passes x unchanged, the rotors give what is commanded.
  Eigen::VectorXd Equilibrium(const std::array<double, 12>& x, const std::array<double, 6>& integ) const;
  // The field at z. broken_input 0 (thrust) to 3 (yaw torque) puts `v` where the controller's
  // command on it would enter (before the rotors' lag), and `command` receives that command; -1:
  // closed.
  Eigen::VectorXd Derivative(const Eigen::VectorXd& z, int broken_input, double v, double* command) const;
  // What the state holds beyond the spec's, for the report ("motor lag 18.8 ms", ...).
  std::vector<std::string> Modelled() const;

 private:
  const quadsim::Scenario& sc_;
  const quadsim::Params& p_;
  quadsim::ControlSetpoint sp_;
  std::vector<int> integ_channels_;
  double lag_s_ = 0;    // 0: no rotor lag
  double delay_s_ = 0;  // measurement delay and half a control period
  double w_est_ = 0, w_gyro_ = 0, w_d_ = 0;  // filter corners [rad/s]; 0: none
  int off_lag_ = 0, off_delay_ = 0, off_filter_ = 0, off_d_ = 0, size_ = 0;
  std::vector<int> filtered_;  // the measured states with an estimator or gyro filter
};

}  // namespace stability
