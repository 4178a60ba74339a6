#include "stability/closed_loop.h"

#include <cmath>
#include <cstdio>

#include "stability/stability.h"

namespace stability {
namespace {

// The measured states the D terms read: the velocity and the body rates.
constexpr int kDStates[6] = {3, 4, 5, 9, 10, 11};

std::string Ms(double s) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3g ms", 1e3 * s);
  return b;
}

}  // namespace

ClosedLoop::ClosedLoop(const quadsim::Scenario& sc, const quadsim::Params& p, const quadsim::ControlSetpoint& sp)
    : sc_(sc), p_(p), sp_(sp), integ_channels_(ActingIntegrators(sc, p)) {
  const quadsim::ControllerOptions& co = sc.controller;
  const double period = sc.dt_s * co.control_divider;
  if (sc.plant.MotorLag()) lag_s_ = 0.5 * (sc.plant.motor_tau_up_s + sc.plant.motor_tau_down_s);
  delay_s_ = period * co.delay_periods + (co.control_divider > 1 ? 0.5 * period : 0.0);
  const double two_pi = 2 * 3.14159265358979323846;
  w_est_ = two_pi * co.estimator_cutoff_hz;
  w_gyro_ = two_pi * co.rate_cutoff_hz;
  w_d_ = two_pi * co.d_cutoff_hz;
  for (int i = 0; i < 12; ++i) {
    if ((i < 9 && w_est_ > 0) || (i >= 9 && w_gyro_ > 0)) filtered_.push_back(i);
  }
  off_lag_ = 12 + static_cast<int>(integ_channels_.size());
  off_delay_ = off_lag_ + (lag_s_ > 0 ? 4 : 0);
  off_filter_ = off_delay_ + (delay_s_ > 0 ? 12 * kDelaySections : 0);
  off_d_ = off_filter_ + static_cast<int>(filtered_.size());
  size_ = off_d_ + (w_d_ > 0 ? 6 : 0);
}

Eigen::VectorXd ClosedLoop::Equilibrium(const std::array<double, 12>& x, const std::array<double, 6>& integ) const {
  Eigen::VectorXd z = Eigen::VectorXd::Zero(size_);
  for (int i = 0; i < 12; ++i) z[i] = x[i];
  for (size_t k = 0; k < integ_channels_.size(); ++k) z[12 + static_cast<int>(k)] = integ[integ_channels_[k]];
  if (lag_s_ > 0) {
    // The rotors give what the controller commands there.
    quadsim::ControllerOptions co = sc_.controller;
    co.anti_windup = quadsim::AntiWindup::kClamp;
    quadsim::ControllerState st;
    st.integral = integ;
    const quadsim::ControllerCommand cmd = quadsim::ControllerStep(p_, sc_.plant, co, 0.0, sp_, x, false, &st);
    z[off_lag_] = cmd.thrust_N;
    for (int a = 0; a < 3; ++a) z[off_lag_ + 1 + a] = cmd.torque_B[a];
  }
  if (delay_s_ > 0) {
    for (int i = 0; i < 12; ++i) {
      for (int k = 0; k < kDelaySections; ++k) z[off_delay_ + i * kDelaySections + k] = x[i];
    }
  }
  for (size_t j = 0; j < filtered_.size(); ++j) z[off_filter_ + static_cast<int>(j)] = x[filtered_[j]];
  if (w_d_ > 0) {
    for (int j = 0; j < 6; ++j) z[off_d_ + j] = x[kDStates[j]];
  }
  return z;
}

Eigen::VectorXd ClosedLoop::Derivative(const Eigen::VectorXd& z, int broken_input, double v, double* command) const {
  Eigen::VectorXd dz = Eigen::VectorXd::Zero(size_);
  std::array<double, 12> x, m;
  std::array<double, 6> integ{};
  for (int i = 0; i < 12; ++i) m[i] = x[i] = z[i];
  for (size_t k = 0; k < integ_channels_.size(); ++k) integ[integ_channels_[k]] = z[12 + static_cast<int>(k)];
  // What the controller measures: the delay's all-pass sections, then the estimator's or the
  // gyro's low-pass, then (velocity and rates) the D term's.
  if (delay_s_ > 0) {
    const double a = delay_s_ / (2 * kDelaySections);
    for (int i = 0; i < 12; ++i) {
      double u = m[i];
      for (int k = 0; k < kDelaySections; ++k) {
        const int s = off_delay_ + i * kDelaySections + k;
        dz[s] = (u - z[s]) / a;
        u = 2 * z[s] - u;
      }
      m[i] = u;
    }
  }
  for (size_t j = 0; j < filtered_.size(); ++j) {
    const int i = filtered_[j], s = off_filter_ + static_cast<int>(j);
    dz[s] = (i < 9 ? w_est_ : w_gyro_) * (m[i] - z[s]);
    m[i] = z[s];
  }
  if (w_d_ > 0) {
    for (int j = 0; j < 6; ++j) {
      const int i = kDStates[j], s = off_d_ + j;
      dz[s] = w_d_ * (m[i] - z[s]);
      m[i] = z[s];
    }
  }
  // The controller's integrators are states: ControllerStep with dt = 0 reads them without
  // integrating (and without its own D-term filter, which is modelled above), and their
  // derivative is the error it reports. Anti-windup acts only at the clamps, away from the
  // operating point, so the clamp rule is the linear one.
  quadsim::ControllerOptions co = sc_.controller;
  co.anti_windup = quadsim::AntiWindup::kClamp;
  quadsim::ControllerState st;
  st.integral = integ;
  const quadsim::ControllerCommand cmd = quadsim::ControllerStep(p_, sc_.plant, co, 0.0, sp_, m, false, &st);
  double wrench[4] = {cmd.thrust_N, cmd.torque_B[0], cmd.torque_B[1], cmd.torque_B[2]};
  if (broken_input >= 0) {
    if (command != nullptr) *command = wrench[broken_input];
    wrench[broken_input] = v;
  }
  if (lag_s_ > 0) {
    for (int k = 0; k < 4; ++k) {
      dz[off_lag_ + k] = (wrench[k] - z[off_lag_ + k]) / lag_s_;
      wrench[k] = z[off_lag_ + k];
    }
  }
  const double r = quadsim::ThrustCoeffRatio(sc_.plant, sc_.controller);
  if (r != 1.0) {
    for (int k = 0; k < 3; ++k) wrench[k] *= r;  // the mixer inverts with the believed b
  }
  const quadsim::MixerOutput mix = quadsim::Mix(sc_.plant, wrench[0], {wrench[1], wrench[2], wrench[3]});
  quadsim::PlantInput in;
  in.thrust_N = mix.thrust_N;
  in.torque_B = mix.torque_B;
  in.rotor_speed_sum = mix.rotor_speed_sum;
  const quadsim::State dx = quadsim::Derivative(sc_.plant, x, in);
  for (int i = 0; i < 12; ++i) dz[i] = dx[i];
  for (size_t k = 0; k < integ_channels_.size(); ++k) dz[12 + static_cast<int>(k)] = cmd.error[integ_channels_[k]];
  return dz;
}

std::vector<std::string> ClosedLoop::Modelled() const {
  std::vector<std::string> out;
  const quadsim::ControllerOptions& co = sc_.controller;
  if (lag_s_ > 0) out.push_back("motor lag " + Ms(lag_s_) + " (the mean of up and down)");
  if (delay_s_ > 0) {
    std::string what = co.delay_periods > 0 ? "measurement delay" : "";
    if (co.control_divider > 1) what += std::string(what.empty() ? "" : " and ") + "half a control period (zero-order hold)";
    out.push_back(what + " " + Ms(delay_s_) + " as " + std::to_string(kDelaySections) + " all-pass sections");
  }
  char b[64];
  if (co.estimator_cutoff_hz > 0) {
    std::snprintf(b, sizeof b, "estimator low-pass %g Hz", co.estimator_cutoff_hz);
    out.push_back(b);
  }
  if (co.rate_cutoff_hz > 0) {
    std::snprintf(b, sizeof b, "gyro low-pass %g Hz", co.rate_cutoff_hz);
    out.push_back(b);
  }
  if (co.d_cutoff_hz > 0) {
    std::snprintf(b, sizeof b, "D-term low-pass %g Hz", co.d_cutoff_hz);
    out.push_back(b);
  }
  return out;
}

}  // namespace stability
