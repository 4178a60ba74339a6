#include "quadsim/controller.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "quadsim/cascade.h"
#include "quadsim/detmath.h"

namespace quadsim {

void ControllerOptions::Validate() const {
  if (!(tilt_max_rad > 0) || !(tilt_max_rad < 1.5)) {
    std::ostringstream os;
    os << "controller.tilt_max_rad must lie in (0, 1.5) rad, got " << tilt_max_rad;
    throw std::invalid_argument(os.str());
  }
  for (int c = 0; c < kNumChannels; ++c) {
    if (std::isnan(integral_max[c]) || integral_max[c] < 0) {
      std::ostringstream os;
      os << "controller.integral_max[" << ChannelName(c) << "] must be >= 0, got "
         << integral_max[c];
      throw std::invalid_argument(os.str());
    }
  }
  if (control_divider < 1) {
    throw std::invalid_argument("controller.control_divider must be >= 1, got " +
                                std::to_string(control_divider));
  }
  if (delay_periods < 0 || delay_periods > kMaxDelayPeriods) {
    throw std::invalid_argument("controller.delay_periods must lie in [0, " + std::to_string(kMaxDelayPeriods) +
                                "], got " + std::to_string(delay_periods));
  }
  const std::pair<const char*, double> cutoffs[] = {
      {"estimator_cutoff_hz", estimator_cutoff_hz}, {"rate_cutoff_hz", rate_cutoff_hz}, {"d_cutoff_hz", d_cutoff_hz}};
  for (const auto& [name, v] : cutoffs) {
    if (!(v >= 0) || !std::isfinite(v)) {
      std::ostringstream os;
      os << "controller." << name << " must be >= 0 (0: no filter), got " << v;
      throw std::invalid_argument(os.str());
    }
  }
  const std::pair<const char*, const std::optional<double>*> positive[] = {
      {"mass_kg", &model.mass_kg}, {"ixx", &model.ixx}, {"iyy", &model.iyy}, {"izz", &model.izz},
      {"thrust_coeff", &model.thrust_coeff}};
  for (const auto& [name, v] : positive) {
    if (*v && !(**v > 0 && std::isfinite(**v))) {
      std::ostringstream os;
      os << "controller.model." << name << " must be > 0, got " << **v;
      throw std::invalid_argument(os.str());
    }
  }
  const std::pair<const char*, const std::optional<double>*> drags[] = {
      {"drag_x", &model.drag_x}, {"drag_y", &model.drag_y}, {"drag_z", &model.drag_z}};
  for (const auto& [name, v] : drags) {
    if (*v && !(**v >= 0 && std::isfinite(**v))) {
      std::ostringstream os;
      os << "controller.model." << name << " must be >= 0, got " << **v;
      throw std::invalid_argument(os.str());
    }
  }
}

void ControllerOptions::ValidateRates(double control_period_s) const {
  const double nyquist = 0.5 / control_period_s;
  const std::pair<const char*, double> cutoffs[] = {
      {"estimator_cutoff_hz", estimator_cutoff_hz}, {"rate_cutoff_hz", rate_cutoff_hz}, {"d_cutoff_hz", d_cutoff_hz}};
  for (const auto& [name, v] : cutoffs) {
    if (v > 0 && !(v < nyquist)) {
      std::ostringstream os;
      os << "controller." << name << " " << v << " Hz must be below the control rate's Nyquist frequency " << nyquist
         << " Hz (control period " << control_period_s << " s)";
      throw std::invalid_argument(os.str());
    }
  }
}

BelievedModel BelievedModelOf(const PlantParams& plant, const ControllerOptions& options) {
  const ControllerModel& m = options.model;
  BelievedModel b;
  b.mass_kg = m.mass_kg.value_or(plant.mass_kg);
  b.inertia = {m.ixx.value_or(plant.ixx), m.iyy.value_or(plant.iyy), m.izz.value_or(plant.izz)};
  b.drag = {m.drag_x.value_or(plant.drag_x), m.drag_y.value_or(plant.drag_y), m.drag_z.value_or(plant.drag_z)};
  b.thrust_coeff = m.thrust_coeff.value_or(plant.thrust_coeff);
  return b;
}

double ThrustCoeffRatio(const PlantParams& plant, const ControllerOptions& options) {
  return options.model.thrust_coeff ? plant.thrust_coeff / *options.model.thrust_coeff : 1.0;
}

const char* AntiWindupName(AntiWindup a) { return a == AntiWindup::kClamp ? "clamp" : "conditional"; }

AntiWindup ParseAntiWindup(const std::string& name) {
  if (name == "clamp") return AntiWindup::kClamp;
  if (name == "conditional") return AntiWindup::kConditional;
  throw std::invalid_argument("controller.anti_windup must be 'clamp' or 'conditional', got '" + name + "'");
}

const char* FeedforwardName(Feedforward f) { return f == Feedforward::kReference ? "reference" : "model"; }

Feedforward ParseFeedforward(const std::string& name) {
  if (name == "reference") return Feedforward::kReference;
  if (name == "model") return Feedforward::kModel;
  throw std::invalid_argument("controller.feedforward must be 'reference' or 'model', got '" + name + "'");
}

ControllerCommand ControllerStep(const std::array<double, kNumParams>& params, const PlantParams& plant,
                                 const ControllerOptions& options, double dt_ctrl_s,
                                 const ControlSetpoint& setpoint, const std::array<double, 12>& measured,
                                 bool rotor_saturated, ControllerState* state) {
  impl::Gains<double> g;
  const std::array<double, kNumParams>* lane = &params;
  impl::LoadGains<double>(&lane, &g);
  const impl::CascadeConfig cfg(plant, options, dt_ctrl_s);
  impl::CascadeMeasurement<double> m;
  for (int a = 0; a < 3; ++a) {
    m.pos[a] = measured[a];
    m.vel[a] = measured[3 + a];
    m.eul[a] = measured[6 + a];
    m.rate_B[a] = measured[9 + a];
  }
  detmath::SinCosN<3>(m.eul, m.sin_eul, m.cos_eul);
  m.inv_cos_theta = 1.0 / m.cos_eul[1];
  impl::CascadeState<double> st;
  for (int c = 0; c < kNumChannels; ++c) {
    st.integ[c] = state->integral[c];
    st.u_prev[c] = state->u_prev[c];
  }
  for (int a = 0; a < 3; ++a) st.att_ref[a] = state->attitude_ref[a];
  st.tilt_clamped = state->tilt_clamped;
  for (int c = 0; c < kNumChannels; ++c) {
    st.d_in[c] = state->d_in[c];
    st.d_out[c] = state->d_out[c];
  }
  st.d_primed = state->d_primed;
  impl::CascadeCommand<double> out;
  impl::CascadeStep<double>(g, cfg, setpoint, m, rotor_saturated, &st, &out);
  for (int c = 0; c < kNumChannels; ++c) {
    state->integral[c] = st.integ[c];
    state->u_prev[c] = st.u_prev[c];
  }
  for (int a = 0; a < 3; ++a) state->attitude_ref[a] = st.att_ref[a];
  state->tilt_clamped = st.tilt_clamped;
  for (int c = 0; c < kNumChannels; ++c) {
    state->d_in[c] = st.d_in[c];
    state->d_out[c] = st.d_out[c];
  }
  state->d_primed = st.d_primed;
  ControllerCommand c;
  c.thrust_N = out.thrust;
  for (int a = 0; a < 3; ++a) c.torque_B[a] = out.torque[a];
  for (int k = 0; k < kNumChannels; ++k) {
    c.u[k] = out.u[k];
    c.error[k] = out.err[k];
  }
  return c;
}

double NlpidTerm(double beta, double k1, double k2, double alpha, double mu) {
  using namespace detmath;
  const double gain = k1 + k2 / (1.0 + Exp(mu * beta * beta));
  const double mag = alpha == 1.0 ? Abs(beta) : PowAbs(beta, alpha);
  return gain * CopySign(mag, beta);
}

const char* CertificateName(Certificate c) {
  switch (c) {
    case Certificate::kCertified:
      return "certified";
    case Certificate::kNotCertified:
      return "not certified";
    case Certificate::kNotApplicable:
      return "not applicable";
  }
  return "?";
}

ChannelCertificate CertifyChannel(const std::array<double, kNumParams>& p, int c) {
  ChannelCertificate out;
  bool applicable = true;
  for (int j = 0; j < 3; ++j) {
    if (std::abs(p[IndexAlpha(c, j)] - 1.0) > 1e-9) applicable = false;
    if (p[IndexMu(c, j)] < 0 || p[IndexK1(c, j)] < 0 || p[IndexK2(c, j)] < 0) applicable = false;
  }
  // Sectors K_j in [K_j1, K_j1 + K_j2 / 2] (Theorem 1); j = 0 is P, 1 is D, 2 is I.
  out.kp_min = p[IndexK1(c, 0)];
  out.kp_max = out.kp_min + 0.5 * p[IndexK2(c, 0)];
  out.kd_min = p[IndexK1(c, 1)];
  out.kd_max = out.kd_min + 0.5 * p[IndexK2(c, 1)];
  out.ki_min = p[IndexK1(c, 2)];
  out.ki_max = out.ki_min + 0.5 * p[IndexK2(c, 2)];
  if (!applicable) {
    out.verdict = Certificate::kNotApplicable;
    out.violation = 1.0;
    return out;
  }
  // Eq. 37 with h = 1: lambda^3 + K_D lambda^2 + K_P lambda + K_I is Hurwitz over the whole box
  // when K_D,min > 0, K_I,min > 0 and K_P,min K_D,min > K_I,max.
  const double v = std::max(0.0, -out.kd_min) + std::max(0.0, -out.ki_min) +
                   std::max(0.0, out.ki_max - out.kp_min * out.kd_min);
  const bool ok = out.kd_min > 0 && out.ki_min > 0 && out.kp_min * out.kd_min > out.ki_max;
  out.verdict = ok ? Certificate::kCertified : Certificate::kNotCertified;
  // Boundary cases (a gain exactly 0, equality in the product) fail with v == 0: give them a
  // small positive violation so that "not certified" is always infeasible.
  out.violation = ok ? 0.0 : std::max(v, 1e-6);
  return out;
}

std::array<ChannelCertificate, kNumChannels> Certify(const std::array<double, kNumParams>& p) {
  std::array<ChannelCertificate, kNumChannels> out;
  for (int c = 0; c < kNumChannels; ++c) out[c] = CertifyChannel(p, c);
  return out;
}

double CertificateViolation(const std::array<ChannelCertificate, kNumChannels>& certs) {
  double v = 0;
  for (const auto& c : certs) v += c.violation;
  return v;
}

}  // namespace quadsim
