#include "stability/stability.h"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "quadsim/plant.h"
#include "stability/closed_loop.h"

namespace stability {
namespace {

using quadsim::kNumChannels;

// The linear gain of eq. 27 at zero error: K_j(0) = K_j1 + K_j2 / (1 + exp(0)).
double EffectiveGain(const quadsim::Params& p, int c, int j) {
  return p[quadsim::IndexK1(c, j)] + 0.5 * p[quadsim::IndexK2(c, j)];
}

// An integrator is a state of the closed loop only when it acts on the output.
bool IntegratorActs(const quadsim::Scenario& sc, const quadsim::Params& p, int c) {
  return EffectiveGain(p, c, 2) != 0.0 && sc.controller.integral_max[c] > 0;
}

bool AllAlphaOne(const quadsim::Params& p) {
  for (int c = 0; c < kNumChannels; ++c) {
    for (int j = 0; j < 3; ++j) {
      if (p[quadsim::IndexAlpha(c, j)] != 1.0) return false;
    }
  }
  return true;
}

std::vector<double> Multiply(const std::vector<double>& a, const std::vector<double>& b) {
  std::vector<double> out(a.size() + b.size() - 1, 0.0);
  for (size_t i = 0; i < a.size(); ++i) {
    for (size_t j = 0; j < b.size(); ++j) out[i + j] += a[i] * b[j];
  }
  return out;
}

std::vector<double> Add(std::vector<double> a, std::vector<double> b) {
  if (a.size() < b.size()) std::swap(a, b);
  const size_t off = a.size() - b.size();
  for (size_t i = 0; i < b.size(); ++i) a[off + i] += b[i];
  return a;
}

// A root at s = 0 for every integrator that does not act: divide it out, as the linearisation
// leaves that integrator out of the state.
std::vector<double> StripZeroRoots(std::vector<double> c) {
  while (c.size() > 1 && c.back() == 0.0) c.pop_back();
  return c;
}

LinearAnalysis Eigenstructure(const Eigen::MatrixXd& jac, double t_s) {
  LinearAnalysis out;
  out.t_s = t_s;
  out.num_states = static_cast<int>(jac.rows());
  Eigen::EigenSolver<Eigen::MatrixXd> es(jac, false);
  if (es.info() != Eigen::Success) throw std::runtime_error("eigenvalue computation did not converge");
  for (int i = 0; i < es.eigenvalues().size(); ++i) out.eigenvalues.push_back(es.eigenvalues()[i]);
  std::sort(out.eigenvalues.begin(), out.eigenvalues.end(),
            [](const auto& a, const auto& b) { return a.real() > b.real(); });
  out.spectral_abscissa = out.eigenvalues.empty() ? 0.0 : out.eigenvalues.front().real();
  out.min_damping_ratio = 1.0;
  for (const auto& l : out.eigenvalues) {
    const double mag = std::abs(l);
    const double zeta = mag > 0 ? -l.real() / mag : 0.0;
    if (zeta < out.min_damping_ratio) {
      out.min_damping_ratio = zeta;
      out.least_damped_frequency_rad_s = mag;
    }
  }
  return out;
}

LinearAnalysis LinearizeAt(const quadsim::Scenario& sc, const quadsim::Params& p,
                           const quadsim::ControlSetpoint& sp, const std::array<double, 12>& x0,
                           const std::array<double, 6>& integ0, double t_s, const LinearOptions& opt) {
  // The plant, the acting integrators and whatever linear dynamics the scenario flies between
  // them (closed_loop.h).
  const ClosedLoop loop(sc, p, sp);
  const int n = loop.size();
  const Eigen::VectorXd z0 = loop.Equilibrium(x0, integ0);
  Eigen::MatrixXd jac(n, n);
  for (int i = 0; i < n; ++i) {
    const double h = opt.step * std::max(1.0, std::abs(z0[i]));
    Eigen::VectorXd zp = z0, zm = z0;
    zp[i] += h;
    zm[i] -= h;
    jac.col(i) = (loop.Derivative(zp, -1, 0.0, nullptr) - loop.Derivative(zm, -1, 0.0, nullptr)) / (2 * h);
  }
  return Eigenstructure(jac, t_s);
}

}  // namespace

std::array<double, 18> ClosedLoopDerivative(const quadsim::Scenario& sc, const quadsim::Params& p,
                                            const quadsim::ControlSetpoint& sp,
                                            const std::array<double, 12>& x,
                                            const std::array<double, 6>& integ) {
  return BrokenLoopDerivative(sc, p, sp, x, integ, -1, 0.0, nullptr);
}

std::vector<int> ActingIntegrators(const quadsim::Scenario& sc, const quadsim::Params& p) {
  std::vector<int> out;
  for (int c = 0; c < kNumChannels; ++c) {
    if (IntegratorActs(sc, p, c)) out.push_back(c);
  }
  return out;
}

std::array<double, 18> BrokenLoopDerivative(const quadsim::Scenario& sc, const quadsim::Params& p,
                                            const quadsim::ControlSetpoint& sp, const std::array<double, 12>& x,
                                            const std::array<double, 6>& integ, int broken_input, double v,
                                            double* command) {
  // The controller's integrators are states here: ControllerStep with dt = 0 reads them without
  // integrating, and their derivative is the error it reports. Anti-windup acts only at the
  // clamps, away from the operating point, so the clamp rule is the linear one.
  quadsim::ControllerOptions co = sc.controller;
  co.anti_windup = quadsim::AntiWindup::kClamp;
  quadsim::ControllerState st;
  st.integral = integ;
  const quadsim::ControllerCommand cmd = quadsim::ControllerStep(p, sc.plant, co, 0.0, sp, x, false, &st);
  // The wrench the plant receives: the controller's, or `v` on the broken input.
  double thrust = cmd.thrust_N;
  std::array<double, 3> torque = cmd.torque_B;
  if (broken_input >= 0) {
    double& u = broken_input == 0 ? thrust : torque[broken_input - 1];
    if (command != nullptr) *command = u;
    u = v;
  }
  const double ratio = quadsim::ThrustCoeffRatio(sc.plant, sc.controller);
  if (ratio != 1.0) {
    thrust *= ratio;  // the mixer inverts with the believed b
    torque[0] *= ratio;
    torque[1] *= ratio;
  }
  const quadsim::MixerOutput mix = quadsim::Mix(sc.plant, thrust, torque);
  quadsim::PlantInput in;
  in.thrust_N = mix.thrust_N;
  in.torque_B = mix.torque_B;
  in.rotor_speed_sum = mix.rotor_speed_sum;
  const quadsim::State dx = quadsim::Derivative(sc.plant, x, in);
  std::array<double, 18> out{};
  for (int i = 0; i < 12; ++i) out[i] = dx[i];
  for (int c = 0; c < kNumChannels; ++c) out[12 + c] = cmd.error[c];
  return out;
}

LinearAnalysis LinearizeAtHover(const quadsim::Scenario& sc, const quadsim::Params& p, const LinearOptions& opt) {
  const quadsim::ControlSetpoint sp{{0, 0, 0}, {0, 0, 0}, {0, 0, 0}, 0};
  std::array<double, 12> x{};
  std::array<double, 6> integ{};
  HoverTrim(sc, p, &x, &integ);
  return LinearizeAt(sc, p, sp, x, integ, -1, opt);
}

void HoverTrim(const quadsim::Scenario& sc, const quadsim::Params& p, std::array<double, 12>* x_out,
               std::array<double, 6>* integ_out) {
  const quadsim::ControlSetpoint sp{{0, 0, 0}, {0, 0, 0}, {0, 0, 0}, 0};
  std::array<double, 12> x{};
  std::array<double, 6> integ{};
  if ((sc.controller.model.mass_kg && *sc.controller.model.mass_kg != sc.plant.mass_kg) ||
      quadsim::ThrustCoeffRatio(sc.plant, sc.controller) != 1.0) {
    // A controller that believes another mass does not hover at zero error: the trim is where the
    // z integrator (or, without one, a height offset) makes up the thrust the thrust law gets
    // wrong. Found by the secant method on the vertical acceleration.
    const bool integral = IntegratorActs(sc, p, quadsim::kChZ);
    auto accel = [&](double v) {
      (integral ? integ[quadsim::kChZ] : x[quadsim::kZ]) = v;
      return ClosedLoopDerivative(sc, p, sp, x, integ)[quadsim::kVz];
    };
    double a = 0, fa = accel(a), b = 1e-3, fb = accel(b);
    for (int k = 0; k < 50 && fb != 0 && fb != fa && std::abs(b - a) > 1e-15; ++k) {
      const double c = b - fb * (b - a) / (fb - fa);
      a = b;
      fa = fb;
      b = c;
      fb = accel(b);
    }
    accel(b);
  }
  *x_out = x;
  *integ_out = integ;
}

LinearAnalysis LinearizeAlongReference(const quadsim::Scenario& sc, const quadsim::Params& p, double t_s,
                                       const LinearOptions& opt) {
  const quadsim::ControlSetpoint sp = quadsim::ReferenceAt(sc.trajectory, t_s);
  std::array<double, 12> x{};
  for (int a = 0; a < 3; ++a) {
    x[a] = sp.pos[a];
    x[3 + a] = sp.vel[a];
  }
  // The attitude the controller trims to with zero error (spec §4's small-angle inversion).
  const double g = sc.plant.gravity, tilt = sc.controller.tilt_max_rad;
  const double c = std::cos(sp.yaw), s = std::sin(sp.yaw);
  // The model feed-forward also asks for the tilt that carries the drag at the reference's speed.
  const bool model = sc.controller.feedforward == quadsim::Feedforward::kModel;
  const quadsim::BelievedModel believed = quadsim::BelievedModelOf(sc.plant, sc.controller);
  const double ux = sp.acc[0] + (model ? believed.drag[0] / believed.mass_kg * sp.vel[0] : 0.0);
  const double uy = sp.acc[1] + (model ? believed.drag[1] / believed.mass_kg * sp.vel[1] : 0.0);
  x[quadsim::kTheta] = std::clamp((ux * c + uy * s) / g, -tilt, tilt);
  x[quadsim::kPhi] = std::clamp((ux * s - uy * c) / g, -tilt, tilt);
  x[quadsim::kPsi] = sp.yaw;
  return LinearizeAt(sc, p, sp, x, {}, t_s, opt);
}

LinearAnalysis LinearizeAlongFlight(const quadsim::Scenario& sc, const quadsim::Params& p, double t_s,
                                    const LinearOptions& opt) {
  if (!(t_s >= 0) || t_s > sc.t_final_s) {
    throw std::invalid_argument("LinearizeAlongFlight: t_s must lie in [0, t_final_s], got " + std::to_string(t_s));
  }
  std::array<double, 12> x{};
  std::array<double, 6> integ{};
  const int steps = static_cast<int>(std::llround(t_s / sc.dt_s)) + 1;
  const bool ok = quadsim::FlyScalar(
      p, sc.plant, sc.controller, sc.dt_s, steps, [&](double t) { return quadsim::ReferenceAt(sc.trajectory, t); },
      [&](double, const quadsim::State& s, const quadsim::ControllerState& cs) {
        x = s;
        integ = cs.integral;
      });
  if (!ok) throw std::invalid_argument("LinearizeAlongFlight: the flight diverges before t = " + std::to_string(t_s));
  return LinearizeAt(sc, p, quadsim::ReferenceAt(sc.trajectory, t_s), x, integ, t_s, opt);
}

std::array<ChannelPolynomial, 4> ChannelPolynomials(const quadsim::Scenario& sc, const quadsim::Params& p) {
  using namespace quadsim;
  // A controller whose model differs from the plant applies its gains scaled by what it believes
  // over what is: m_model / m on z (the thrust law), I_model / I on each attitude axis (tau = I U).
  const quadsim::BelievedModel believed = quadsim::BelievedModelOf(sc.plant, sc.controller);
  const double plant_inertia[3] = {sc.plant.ixx, sc.plant.iyy, sc.plant.izz};
  // A mixer that inverts with another b than the rotors' scales the thrust and the roll and pitch
  // torques by b / b_model as well.
  const double b_ratio = quadsim::ThrustCoeffRatio(sc.plant, sc.controller);
  auto authority = [&](int c) {
    if (c == kChZ) return b_ratio == 1.0 ? believed.mass_kg / sc.plant.mass_kg : b_ratio * believed.mass_kg / sc.plant.mass_kg;
    if (c == kChPsi) return believed.inertia[2] / plant_inertia[2];
    if (c >= kChPhi) {
      const double r = believed.inertia[c - kChPhi] / plant_inertia[c - kChPhi];
      return b_ratio == 1.0 ? r : b_ratio * r;
    }
    return 1.0;
  };
  auto gains = [&](int c, double* kp, double* kd, double* ki) {
    const double r = authority(c);
    *kp = r * EffectiveGain(p, c, 0);
    *kd = r * EffectiveGain(p, c, 1);
    *ki = sc.controller.integral_max[c] > 0 ? r * EffectiveGain(p, c, 2) : 0.0;
  };
  // Cascaded translation channel at hover (spec §2, §4, psi = 0): x'' = g theta - a x',
  // theta'' = U_theta, theta_ref = U_x / g (y and phi: y'' = -g phi - a y', phi_ref = -U_y / g, the
  // same polynomial). With P_att = s^3 + Kd s^2 + Kp s + Ki for the attitude loop:
  //   s^2 (s + a) P_att(s) + (Kp_att s + Ki_att) (Kd s^2 + Kp s + Ki) = 0.
  auto cascade = [&](int pos, int att, double drag, const char* name) {
    double kp, kd, ki, kpa, kda, kia;
    gains(pos, &kp, &kd, &ki);
    gains(att, &kpa, &kda, &kia);
    const double a = drag / sc.plant.mass_kg;
    const std::vector<double> p_att = {1, kda, kpa, kia};
    const std::vector<double> lhs = Multiply({1, a, 0, 0}, p_att);
    const std::vector<double> rhs = Multiply({kpa, kia}, {kd, kp, ki});
    ChannelPolynomial out;
    out.name = name;
    out.coefficients = StripZeroRoots(Add(lhs, rhs));
    return out;
  };
  std::array<ChannelPolynomial, 4> out;
  out[0] = cascade(kChX, kChTheta, sc.plant.drag_x, "x-theta");
  out[1] = cascade(kChY, kChPhi, sc.plant.drag_y, "y-phi");
  {
    // z'' = U_z - a z' (the thrust divides out the tilt): s^3 + (a + Kd) s^2 + Kp s + Ki.
    double kp, kd, ki;
    gains(kChZ, &kp, &kd, &ki);
    out[2].name = "z";
    out[2].coefficients = StripZeroRoots({1, sc.plant.drag_z / sc.plant.mass_kg + kd, kp, ki});
  }
  {
    // psi'' = U_psi at hover (no gyroscopic coupling: the rotor speeds are equal).
    double kp, kd, ki;
    gains(kChPsi, &kp, &kd, &ki);
    out[3].name = "psi";
    out[3].coefficients = StripZeroRoots({1, kd, kp, ki});
  }
  for (auto& ch : out) {
    ch.rhp_roots = RouthRightHalfPlaneRoots(ch.coefficients);
    double sa = -INFINITY;
    for (const auto& r : PolynomialRoots(ch.coefficients)) sa = std::max(sa, r.real());
    ch.spectral_abscissa = sa;
    ch.hurwitz = ch.rhp_roots == 0 && sa < 0;
  }
  return out;
}

int RouthRightHalfPlaneRoots(const std::vector<double>& coefficients) {
  std::vector<double> c = coefficients;
  if (c.empty() || c[0] == 0) throw std::invalid_argument("Routh-Hurwitz needs a leading coefficient != 0");
  const int n = static_cast<int>(c.size()) - 1;
  if (n == 0) return 0;
  const int cols = n / 2 + 1;
  double scale = 0;
  for (double v : c) scale = std::max(scale, std::abs(v));
  const double eps = 1e-12 * scale;
  std::vector<std::vector<double>> rows(n + 1, std::vector<double>(cols + 1, 0.0));
  for (int i = 0; i <= n; ++i) rows[i % 2][i / 2] = c[i];
  for (int r = 2; r <= n; ++r) {
    const std::vector<double>& a = rows[r - 2];
    std::vector<double>& b = rows[r - 1];
    bool zero_row = true;
    for (double v : b) zero_row = zero_row && v == 0.0;
    if (zero_row) {
      // Roots symmetric about the origin: replace the row by the derivative of the auxiliary
      // polynomial of the row above (power n - r + 2, every other power).
      const int p = n - r + 2;
      for (int k = 0; k < cols; ++k) b[k] = a[k] * (p - 2 * k);
    }
    if (b[0] == 0.0) b[0] = eps;
    for (int k = 0; k < cols; ++k) rows[r][k] = (b[0] * a[k + 1] - a[0] * b[k + 1]) / b[0];
  }
  int changes = 0;
  for (int r = 1; r <= n; ++r) {
    const double prev = rows[r - 1][0] == 0.0 ? eps : rows[r - 1][0];
    const double cur = rows[r][0] == 0.0 ? eps : rows[r][0];
    if ((prev > 0) != (cur > 0)) ++changes;
  }
  return changes;
}

std::vector<std::complex<double>> PolynomialRoots(const std::vector<double>& coefficients) {
  const int n = static_cast<int>(coefficients.size()) - 1;
  if (n <= 0) return {};
  Eigen::MatrixXd comp = Eigen::MatrixXd::Zero(n, n);
  for (int j = 0; j < n; ++j) comp(0, j) = -coefficients[j + 1] / coefficients[0];
  for (int i = 1; i < n; ++i) comp(i, i - 1) = 1.0;
  Eigen::EigenSolver<Eigen::MatrixXd> es(comp, false);
  std::vector<std::complex<double>> out;
  for (int i = 0; i < n; ++i) out.push_back(es.eigenvalues()[i]);
  return out;
}

std::vector<std::string> DynamicsInTheLinearisation(const quadsim::Scenario& sc) {
  const quadsim::Params none{};
  return ClosedLoop(sc, none, quadsim::ControlSetpoint{}).Modelled();
}

StabilityReport Analyze(const quadsim::Scenario& sc, const quadsim::Params& p, const LinearOptions& opt) {
  StabilityReport r;
  r.dynamics = DynamicsInTheLinearisation(sc);
  r.exact = AllAlphaOne(p);
  r.hover = LinearizeAtHover(sc, p, opt);
  r.worst_spectral_abscissa = r.hover.spectral_abscissa;
  r.worst_min_damping_ratio = r.hover.min_damping_ratio;
  for (int i = 0; i < opt.reference_points; ++i) {
    const double t = opt.reference_points == 1 ? 0.0 : sc.t_final_s * i / (opt.reference_points - 1);
    r.along_reference.push_back(LinearizeAlongReference(sc, p, t, opt));
    r.worst_spectral_abscissa = std::max(r.worst_spectral_abscissa, r.along_reference.back().spectral_abscissa);
    r.worst_min_damping_ratio = std::min(r.worst_min_damping_ratio, r.along_reference.back().min_damping_ratio);
  }
  r.channels = ChannelPolynomials(sc, p);
  r.sector = quadsim::Certify(p);
  if (opt.margins) {
    MarginOptions mo;
    mo.jacobian_step = opt.step;
    r.margins = PlantInputMargins(sc, p, mo);
  }
  return r;
}

}  // namespace stability
