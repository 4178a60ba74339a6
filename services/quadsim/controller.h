// The nonlinear PID law of eq. 27 and the stability certificate of Theorem 1 (spec §4, §7).
//
// F_j(beta) = K_j(beta) |beta|^alpha_j sign(beta),  K_j(beta) = K_j1 + K_j2 / (1 + exp(mu_j beta^2)).
// The cascade that applies it to the six channels is the pure step of cascade.h; ControllerStep
// below is its scalar instantiation, the one the simulation kernel runs over one lane.
#pragma once

#include <array>
#include <optional>
#include <string>

#include "quadsim/tuning_space.h"

namespace quadsim {

// How the integrators are kept from winding up (spec §4 fixes only the clamp).
enum class AntiWindup {
  kClamp,        // |int e| <= i_max, always integrating (the default; the paper's reading)
  kConditional,  // also stop integrating while the channel's actuator is saturated (rotors for
                 // z and attitude, the tilt clamp for x and y) and the error pushes further into it
};
const char* AntiWindupName(AntiWindup a);
AntiWindup ParseAntiWindup(const std::string& name);  // throws std::invalid_argument

// What the cascade takes from the reference besides its position (spec §4 fixes only the first).
enum class Feedforward {
  kReference,  // eq. 31 as the spec reads it: U = r'' + NLPID; the attitude loop's rate reference
               // is 0 (the default; the paper's reading)
  kModel,      // also what the model says the reference needs: the drag it meets (U gets A v_ref / m),
               // and the rate and acceleration of the tilt that feed-forward asks for (from the
               // reference's jerk and snap) and of the yaw reference, as the inner loop's references
};
const char* FeedforwardName(Feedforward f);
Feedforward ParseFeedforward(const std::string& name);  // throws std::invalid_argument

// Options of the cascade (spec §4). Defaults are the job specification's defaults.
// What the cascade believes of the vehicle: the mass of the thrust law (eq. 30), the inertias of
// tau = I U, the drag of the model feed-forward. An unset field is the plant's, so by default the
// controller knows the plant exactly; set, the plant still flies the true values (a payload the
// model does not know, a mis-measured inertia).
struct ControllerModel {
  std::optional<double> mass_kg, ixx, iyy, izz, drag_x, drag_y, drag_z;
  // The rotors' thrust coefficient b the flight controller's mixer inverts with: a true b off by a
  // factor makes the thrust and the roll and pitch torques off by it.
  std::optional<double> thrust_coeff;
  bool Empty() const { return !mass_kg && !ixx && !iyy && !izz && !drag_x && !drag_y && !drag_z && !thrust_coeff; }
};
// The model resolved against the plant: every value the cascade uses.
struct BelievedModel {
  double mass_kg = 0;
  std::array<double, 3> inertia{};  // ixx, iyy, izz [kg m^2]
  std::array<double, 3> drag{};     // A per axis [kg/s]
  double thrust_coeff = 0;          // b of the mixer [N s^2]
};
struct PlantParams;

struct ControllerOptions {
  double tilt_max_rad = 0.5;  // clamp on the attitude setpoints phi_ref, theta_ref
  // Integral clamp |int e| <= i_max per channel (x, y, z, phi, theta, psi): the anti-windup.
  // 0 disables the integral; +infinity disables the clamp.
  std::array<double, kNumChannels> integral_max{10, 10, 10, 10, 10, 10};
  int control_divider = 1;  // the controller runs every `control_divider` integration steps
  // What the firmware sees (docs/model.md "Sensors and firmware"), each off by default: the
  // measurement reaches the controller `delay_periods` control periods late; the estimator's
  // first-order low-pass on position, velocity and attitude, the gyro's on the body rates, and the
  // D-term low-pass on every channel's error rate, each with its -3 dB cut-off [Hz] (0: no filter).
  int delay_periods = 0;
  double estimator_cutoff_hz = 0, rate_cutoff_hz = 0, d_cutoff_hz = 0;
  AntiWindup anti_windup = AntiWindup::kClamp;
  Feedforward feedforward = Feedforward::kReference;
  ControllerModel model;

  void Validate() const;
  // Throws std::invalid_argument when a filter's cut-off is not below the control rate's Nyquist
  // frequency 1 / (2 period).
  void ValidateRates(double control_period_s) const;
  bool Sensing() const {
    return delay_periods > 0 || estimator_cutoff_hz > 0 || rate_cutoff_hz > 0;
  }
};
// The longest measurement delay a scenario may ask for, in control periods.
constexpr int kMaxDelayPeriods = 50;
BelievedModel BelievedModelOf(const PlantParams& plant, const ControllerOptions& options);
// What the rotors give for what the controller's mixer asks: b / b_believed on the thrust and the
// roll and pitch torques (1 when the controller knows b).
double ThrustCoeffRatio(const PlantParams& plant, const ControllerOptions& options);

// What the controller is asked to follow at one instant: position, its analytic rate and
// acceleration (feed-forward, zero for steps), and yaw. The higher derivatives are read by the
// model feed-forward only (Feedforward::kModel).
struct ControlSetpoint {
  double pos[3]{}, vel[3]{}, acc[3]{}, yaw = 0;
  double jerk[3]{}, snap[3]{}, yaw_rate = 0, yaw_acc = 0;
};

// The controller's own state (integrators, last setpoints, what anti-windup remembers). Starts
// at zero, as the vehicle starts at rest.
struct ControllerState {
  std::array<double, kNumChannels> integral{};
  std::array<double, 3> attitude_ref{};  // phi_ref, theta_ref, psi_ref
  std::array<double, kNumChannels> u_prev{};
  bool tilt_clamped = false;
  // The D-term low-pass's last input and output per channel (ControllerOptions::d_cutoff_hz),
  // and whether it has seen its first sample (it starts at that sample).
  std::array<double, kNumChannels> d_in{}, d_out{};
  bool d_primed = false;
};

struct ControllerCommand {
  double thrust_N = 0;               // requested ft (before the mixer)
  std::array<double, 3> torque_B{};  // requested tau
  std::array<double, kNumChannels> u{};      // NLPID outputs (desired (angular) accelerations)
  std::array<double, kNumChannels> error{};  // e per channel, as integrated
};

struct PlantParams;

// One update of the cascade (spec §4) for one vehicle: `measured` is the 12-state as the
// controller sees it (spec §1 layout), `rotor_saturated` the mixer's flag from the last update.
// dt_ctrl_s is the integration step of the integrators (0 leaves them unchanged).
ControllerCommand ControllerStep(const std::array<double, kNumParams>& params, const PlantParams& plant,
                                 const ControllerOptions& options, double dt_ctrl_s,
                                 const ControlSetpoint& setpoint, const std::array<double, 12>& measured,
                                 bool rotor_saturated, ControllerState* state);

// One NLPID term, eq. 27 (the deterministic kernel's arithmetic, one lane).
double NlpidTerm(double beta, double k1, double k2, double alpha, double mu);

// Spec §7, per channel.
enum class Certificate { kCertified, kNotCertified, kNotApplicable };
const char* CertificateName(Certificate c);

struct ChannelCertificate {
  Certificate verdict = Certificate::kNotApplicable;
  // Sector bounds of the three gains (P on e, D on e-dot, I on the integral).
  double kp_min = 0, kp_max = 0, kd_min = 0, kd_max = 0, ki_min = 0, ki_max = 0;
  // How far the channel is from the certificate's conditions (0 when certified).
  double violation = 0;
};

ChannelCertificate CertifyChannel(const std::array<double, kNumParams>& params, int channel);
std::array<ChannelCertificate, kNumChannels> Certify(const std::array<double, kNumParams>& params);
// Sum of the channels' violations; a channel that is not applicable counts 1.
double CertificateViolation(const std::array<ChannelCertificate, kNumChannels>& certs);

}  // namespace quadsim
