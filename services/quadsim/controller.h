// The nonlinear PID law of eq. 27 and the stability certificate of Theorem 1 (spec §4, §7).
//
// F_j(beta) = K_j(beta) |beta|^alpha_j sign(beta),  K_j(beta) = K_j1 + K_j2 / (1 + exp(mu_j beta^2)).
// The cascade that applies it to the six channels lives in the simulation kernel (sim_kernel.h);
// its state is an explicit struct there, so one process can run any number of simulations.
#pragma once

#include <array>
#include <string>

#include "quadsim/tuning_space.h"

namespace quadsim {

// Options of the cascade (spec §4). Defaults are the job specification's defaults.
struct ControllerOptions {
  double tilt_max_rad = 0.5;  // clamp on the attitude setpoints phi_ref, theta_ref
  // Integral clamp |int e| <= i_max per channel (x, y, z, phi, theta, psi): the anti-windup.
  // 0 disables the integral; +infinity disables the clamp.
  std::array<double, kNumChannels> integral_max{10, 10, 10, 10, 10, 10};
  int control_divider = 1;  // the controller runs every `control_divider` integration steps

  void Validate() const;
};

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
