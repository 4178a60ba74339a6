// Closed-loop stability of the cascaded NLPID quadcopter (spec §7), with Eigen.
//
// Three statements, each named for what it is:
//  1. The closed-loop linearisation: the 12 plant states plus the controller's integrators (and the
//     rotors' lag, the measurement delay and the filters when the scenario flies them,
//     closed_loop.h), the vector field of the very controller the simulation runs
//     (quadsim::ControllerStep) and the plant's equations, differentiated numerically at hover and at frozen points along the
//     reference. Its eigenvalues give the spectral abscissa (the slowest growth/decay rate, 1/s)
//     and the least-damped mode. This is what stability statements rest on.
//  2. The exact linear test of the coupled channels at hover: the characteristic polynomial of
//     x-theta (and y-phi, z, psi) with the effective gains K_j1 + K_j2 / 2, and Routh-Hurwitz.
//     At hover the linearisation decouples into exactly these four blocks, so 1 and 2 agree.
//  3. Theorem 1's per-channel sector condition (quadsim::Certify), which treats each channel alone
//     with a perfect attitude loop under x and y: a statement about decoupled, frozen-gain loops,
//     not about the closed loop.
//
// The linearisation is local: it says how small perturbations grow or decay, not what happens
// after a large step saturates the tilt or the rotors.
#pragma once

#include <array>
#include <complex>
#include <optional>
#include <string>
#include <vector>

#include "quadsim/evaluate.h"
#include "quadsim/scenario.h"
#include "stability/margins.h"

namespace stability {

struct LinearOptions {
  // Central-difference step of the numerical Jacobian, per state. With alpha != 1 the NLPID has no
  // derivative at zero error; the figures are then secant slopes at this amplitude.
  double step = 1e-6;
  // Frozen-time points along the reference (evenly spaced over [0, t_f]); 0: hover only.
  int reference_points = 0;
  // Also the classical margins of the loops at the plant input (stability/margins.h).
  bool margins = false;
};

// The eigen-structure of one linearisation.
struct LinearAnalysis {
  double t_s = -1;  // point along the reference; -1 for hover
  int num_states = 0;  // 12 + the integrators that act (K_I != 0 and i_max > 0)
  std::vector<std::complex<double>> eigenvalues;  // [1/s], sorted by real part, largest first
  double spectral_abscissa = 0;                   // max Re(lambda) [1/s]
  double min_damping_ratio = 1;                   // zeta = -Re / |lambda| of the least-damped mode
  double least_damped_frequency_rad_s = 0;        // its natural frequency |lambda|
  bool Stable(double margin = 0) const { return spectral_abscissa < -margin; }
};

// The linear characteristic polynomial of a channel block at hover, highest power first.
struct ChannelPolynomial {
  std::string name;  // "x-theta", "y-phi", "z", "psi"
  std::vector<double> coefficients;
  int rhp_roots = 0;  // sign changes in the first column of the Routh array
  bool hurwitz = false;
  double spectral_abscissa = 0;  // from the roots (companion matrix)
};

struct StabilityReport {
  // True when every alpha is 1: the linearisation exists and parts 1-2 are exact local
  // statements. Otherwise they are secant estimates at LinearOptions::step.
  bool exact = true;
  LinearAnalysis hover;
  std::vector<LinearAnalysis> along_reference;
  // The worst point along the reference (hover when no points were asked for).
  double worst_spectral_abscissa = 0;
  double worst_min_damping_ratio = 1;
  std::array<ChannelPolynomial, 4> channels;
  std::array<quadsim::ChannelCertificate, quadsim::kNumChannels> sector;  // Theorem 1
  // Gain, phase, delay and disk margins and the sensitivity peak at the plant input, at hover
  // (when LinearOptions::margins asked for them).
  std::optional<std::array<LoopMargins, kNumPlantInputs>> margins;
  // What the linearisation holds beyond spec §1-4 (DynamicsInTheLinearisation).
  std::vector<std::string> dynamics;
};

// The scenario's rotor and firmware dynamics as the linearisations hold them (closed_loop.h): the
// rotors' lag (the mean time constant), the measurement delay and half a control period as
// all-pass sections, and the estimator, gyro and D-term low-passes. Empty for spec §1-4's model.
std::vector<std::string> DynamicsInTheLinearisation(const quadsim::Scenario& scenario);

// The closed-loop vector field at plant state x and integrator values `integ` for a frozen
// setpoint: the plant's derivative under the controller's command, and the integrators' e.
std::array<double, 18> ClosedLoopDerivative(const quadsim::Scenario& scenario, const quadsim::Params& params,
                                            const quadsim::ControlSetpoint& setpoint,
                                            const std::array<double, 12>& x,
                                            const std::array<double, 6>& integ);

// The closed loop's field with one plant input broken (0 thrust, 1-3 the body torques; -1: none):
// the plant receives `v` there, and `command` (if given) receives what the controller commands on
// it. The margins at the plant input are linearised from it (stability/margins.h).
std::array<double, 18> BrokenLoopDerivative(const quadsim::Scenario& scenario, const quadsim::Params& params,
                                            const quadsim::ControlSetpoint& setpoint, const std::array<double, 12>& x,
                                            const std::array<double, 6>& integ, int broken_input, double v,
                                            double* command);
// The channels whose integrators are states of the closed loop (K_I != 0 and i_max > 0).
std::vector<int> ActingIntegrators(const quadsim::Scenario& scenario, const quadsim::Params& params);
// The hover the closed loop holds at the origin: all zero, except that a controller believing
// another mass than the plant's needs its z integrator (or, without one, a height offset) to make
// up the thrust its thrust law gets wrong; found by the secant method.
void HoverTrim(const quadsim::Scenario& scenario, const quadsim::Params& params, std::array<double, 12>* x,
               std::array<double, 6>* integ);

// Linearisation at hover (the trim above; the setpoint at the origin).
LinearAnalysis LinearizeAtHover(const quadsim::Scenario& scenario, const quadsim::Params& params,
                                const LinearOptions& options = {});
// Linearisation at the reference's point at time t (frozen time): state on the reference with the
// attitude the controller trims to, rates and integrators zero.
LinearAnalysis LinearizeAlongReference(const quadsim::Scenario& scenario, const quadsim::Params& params,
                                       double t_s, const LinearOptions& options = {});

// Linearisation at the flown closed loop at time t (frozen time): the state and the integrators
// that the nominal flight (quadsim::FlyScalar, no wind or noise) has at t, and the reference's
// setpoint there. Unlike the point on the reference, it includes the tracking error and what the
// integrators carry (drag compensation, the error's integral), at which the NLPID's gain
// K(beta) = K1 + K2 / (1 + exp(mu beta^2)) is no longer K1 + K2 / 2: it is the linearisation that
// predicts how a small perturbation given at t grows or decays. Throws std::invalid_argument for
// a t outside the flight or a flight that diverges before t.
LinearAnalysis LinearizeAlongFlight(const quadsim::Scenario& scenario, const quadsim::Params& params, double t_s,
                                    const LinearOptions& options = {});

// The four channel polynomials at hover (effective gains K_j1 + K_j2 / 2, the linear part of
// eq. 27 at zero error).
std::array<ChannelPolynomial, 4> ChannelPolynomials(const quadsim::Scenario& scenario,
                                                    const quadsim::Params& params);
// Routh-Hurwitz: the number of roots in the closed right half-plane's interior, from the sign
// changes of the first column (a zero entry is replaced by a small epsilon).
int RouthRightHalfPlaneRoots(const std::vector<double>& coefficients);
std::vector<std::complex<double>> PolynomialRoots(const std::vector<double>& coefficients);

StabilityReport Analyze(const quadsim::Scenario& scenario, const quadsim::Params& params,
                        const LinearOptions& options = {});

}  // namespace stability
