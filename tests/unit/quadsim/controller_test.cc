#include "quadsim/controller.h"

#include "quadsim/evaluate.h"
#include "quadsim/plant.h"
#include "quadsim/scenario.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <tuple>
#include <vector>
#include <cstdio>

namespace quadsim {
namespace {

TEST(Nlpid, ZeroInZeroOut) {
  EXPECT_EQ(NlpidTerm(0.0, 3, 4, 1.0, 1.0), 0.0);
  EXPECT_EQ(NlpidTerm(0.0, 3, 4, 0.7, 2.0), 0.0);
}

TEST(Nlpid, MuZeroIsLinearWithHalfK2) {
  for (double b : {-2.0, -0.1, 0.3, 5.0}) {
    EXPECT_NEAR(NlpidTerm(b, 3, 4, 1.0, 0.0), (3 + 2) * b, 1e-15 * std::abs(b) * 5);
  }
}

TEST(Nlpid, LargeMuLeavesK1) {
  for (double b : {-2.0, -0.1, 0.3, 5.0}) EXPECT_NEAR(NlpidTerm(b, 3, 4, 1.0, 1e6), 3 * b, 1e-12);
}

TEST(Nlpid, ExponentShapesTheMagnitudeAndKeepsTheSign) {
  EXPECT_NEAR(NlpidTerm(4.0, 1, 0, 0.5, 0), 2.0, 1e-14);
  EXPECT_NEAR(NlpidTerm(-4.0, 1, 0, 0.5, 0), -2.0, 1e-14);
  EXPECT_NEAR(NlpidTerm(2.0, 1, 0, 1.5, 0), std::pow(2.0, 1.5), 1e-14);
}

std::array<double, kNumParams> Gains(double kp, double kd, double ki) {
  std::array<double, kNumParams> p{};
  for (int c = 0; c < kNumChannels; ++c) {
    p[IndexK1(c, 0)] = kp;
    p[IndexK1(c, 1)] = kd;
    p[IndexK1(c, 2)] = ki;
    for (int j = 0; j < 3; ++j) {
      p[IndexAlpha(c, j)] = 1.0;
      p[IndexMu(c, j)] = 1.0;
    }
  }
  return p;
}

TEST(Certificate, HurwitzBoxConditions) {
  EXPECT_EQ(CertifyChannel(Gains(2, 3, 1), kChX).verdict, Certificate::kCertified);
  EXPECT_EQ(CertifyChannel(Gains(1, 1, 2), kChX).verdict, Certificate::kNotCertified);  // Kp Kd < Ki
  EXPECT_EQ(CertifyChannel(Gains(1, 0, 0.1), kChX).verdict, Certificate::kNotCertified);  // Kd = 0
  auto p = Gains(2, 3, 1);
  p[IndexK2(kChX, 2)] = 20;  // Ki,max = 1 + 10 = 11 > Kp Kd = 6
  EXPECT_EQ(CertifyChannel(p, kChX).verdict, Certificate::kNotCertified);
  EXPECT_GT(CertifyChannel(p, kChX).violation, 4.9);
  p = Gains(2, 3, 1);
  p[IndexAlpha(kChY, 1)] = 1.2;
  EXPECT_EQ(CertifyChannel(p, kChY).verdict, Certificate::kNotApplicable);
  EXPECT_EQ(CertifyChannel(p, kChX).verdict, Certificate::kCertified);
  EXPECT_EQ(CertificateViolation(Certify(Gains(2, 3, 1))), 0.0);
}


// The linear case (alpha = 1, K_j2 = 0) in closed form: outer loop, setpoints, thrust, inner loop.
TEST(ControllerStep, LinearGainsInClosedForm) {
  const auto p = Gains(2, 3, 0.5);
  const PlantParams plant;
  ControllerOptions opt;
  ControlSetpoint sp{{1.0, -0.5, 0.2}, {0.1, 0.0, 0.0}, {0.0, 0.0, 0.3}, 0.0};
  std::array<double, 12> meas{};
  ControllerState st;
  const double dt = 0.01;
  const ControllerCommand c = ControllerStep(p, plant, opt, dt, sp, meas, false, &st);
  // Outer loop: U = acc_ref + Kp e + Kd e' + Ki int e, with int e = e dt after the first update.
  const double ux = 0.0 + 2 * 1.0 + 3 * 0.1 + 0.5 * (1.0 * dt);
  const double uy = 0.0 + 2 * -0.5 + 0.5 * (-0.5 * dt);
  const double uz = 2 * 0.2 + 0.5 * (0.2 * dt);
  EXPECT_NEAR(c.u[kChX], ux, 1e-14);
  EXPECT_NEAR(c.u[kChY], uy, 1e-14);
  EXPECT_NEAR(c.u[kChZ], uz, 1e-14);
  // Setpoints at psi = 0: theta_ref = U_x / g (clamped to 0.5 rad), phi_ref = -U_y / g.
  EXPECT_NEAR(st.attitude_ref[1], std::min(ux / plant.gravity, 0.5), 1e-14);
  EXPECT_NEAR(st.attitude_ref[0], -uy / plant.gravity, 1e-14);
  EXPECT_NEAR(c.thrust_N, plant.mass_kg * (plant.gravity + 0.3 + uz), 1e-12);
  // Inner loop at rest: U_phi = Kp e + Ki e dt, torque = I U.
  const double e_th = st.attitude_ref[1];
  EXPECT_NEAR(c.torque_B[1], plant.iyy * (2 * e_th + 0.5 * e_th * dt), 1e-15);
  EXPECT_NEAR(st.integral[kChX], 1.0 * dt, 1e-16);
  EXPECT_NEAR(c.error[kChTheta], e_th, 1e-16);
}

TEST(ControllerStep, TiltClampAndIntegralClamp) {
  auto p = Gains(100, 0, 1);
  const PlantParams plant;
  ControllerOptions opt;
  opt.integral_max.fill(0.05);
  ControlSetpoint sp{{10.0, 0, 0}, {0, 0, 0}, {0, 0, 0}, 0.0};
  std::array<double, 12> meas{};
  ControllerState st;
  for (int k = 0; k < 100; ++k) ControllerStep(p, plant, opt, 0.01, sp, meas, false, &st);
  EXPECT_EQ(st.attitude_ref[1], opt.tilt_max_rad);
  EXPECT_TRUE(st.tilt_clamped);
  EXPECT_EQ(st.integral[kChX], 0.05);
}

// Conditional integration holds an integrator while its actuator saturates in the direction the
// error pushes, and integrates as usual otherwise.
TEST(ControllerStep, ConditionalIntegrationStopsWindUp) {
  const auto p = Gains(100, 0, 1);
  const PlantParams plant;
  ControllerOptions clamp, cond;
  cond.anti_windup = AntiWindup::kConditional;
  ControlSetpoint sp{{10.0, 0, 2.0}, {0, 0, 0}, {0, 0, 0}, 0.0};
  std::array<double, 12> meas{};
  ControllerState a, b;
  for (int k = 0; k < 50; ++k) {
    ControllerStep(p, plant, clamp, 0.01, sp, meas, true, &a);
    ControllerStep(p, plant, cond, 0.01, sp, meas, true, &b);
  }
  EXPECT_NEAR(a.integral[kChX], 50 * 10.0 * 0.01, 1e-9);
  // The first update integrates (nothing was clamped yet); after that the tilt clamp holds it.
  EXPECT_NEAR(b.integral[kChX], 10.0 * 0.01, 1e-12);
  EXPECT_NEAR(b.integral[kChZ], 2.0 * 0.01, 1e-12);  // rotors saturated, e_z > 0, U_z > 0
  // An error of the other sign unwinds even while saturated.
  sp.pos[0] = -10.0;
  const double before = b.integral[kChX];
  ControllerStep(p, plant, cond, 0.01, sp, meas, true, &b);
  EXPECT_LT(b.integral[kChX], before);
}

// The simulation runs this very step: replaying ControllerStep over a trace's true states (no
// noise) reproduces the kernel's requested wrench bit for bit, with either anti-windup rule and
// either feed-forward (the model's on Case 1, whose sinusoids give it work).
TEST(ControllerStep, ReplayReproducesTheKernelsCommands) {
  // Rotor limits that saturate now and then, so that conditional integration acts.
  const std::vector<std::tuple<AntiWindup, Feedforward, const char*, double>> runs = {
      {AntiWindup::kClamp, Feedforward::kReference, "square", 700},
      {AntiWindup::kConditional, Feedforward::kReference, "square", 700},
      {AntiWindup::kConditional, Feedforward::kModel, "helical", 680}};
  for (const auto& [aw, ff, preset, rotor_max] : runs) {
    SCOPED_TRACE(std::string(preset) + " " + AntiWindupName(aw) + " " + FeedforwardName(ff));
    Scenario sc = PresetScenario(preset);
    sc.t_final_s = 20;
    sc.controller.anti_windup = aw;
    sc.controller.feedforward = ff;
    sc.plant.rotor_speed_max = rotor_max;
    const auto ps = Prepare(sc);
    auto p = Gains(4, 3, 1);
    for (int c = 3; c < 6; ++c) {
      p[IndexK1(c, 0)] = 9;
      p[IndexK1(c, 1)] = 5;
      p[IndexK2(c, 0)] = 2;
    }
    const DetailedResult r = EvaluateDetailed(*ps, p, true);
    ASSERT_EQ(r.trace.size(), static_cast<size_t>(ps->num_steps));
    ControllerState st;
    bool saturated = false;
    int saturated_updates = 0;
    for (size_t k = 0; k < r.trace.size(); ++k) {
      std::array<double, 12> meas;
      for (int i = 0; i < 12; ++i) meas[i] = r.trace[k].state[i];
      const ControllerCommand c =
          ControllerStep(p, sc.plant, sc.controller, sc.dt_s, ps->ref[k], meas, saturated, &st);
      ASSERT_EQ(c.thrust_N, r.trace[k].demand[0]) << "step " << k;
      for (int a = 0; a < 3; ++a) ASSERT_EQ(c.torque_B[a], r.trace[k].demand[1 + a]) << "step " << k;
      saturated = Mix(sc.plant, c.thrust_N, c.torque_B).saturated;
      saturated_updates += saturated;
    }
    EXPECT_GT(saturated_updates, 0);
  }
}

// With every gain at zero the controller is feed-forward alone. A vehicle started on the reference
// (position, velocity, the trim tilt and its rate) then stays on it only as far as the feed-forward
// supplies what the plant needs: eq. 31's r'' leaves the drag A v / m unsupplied and the tilt rate
// and acceleration of the inner loop at zero, so it drifts off; the model feed-forward supplies
// them, and what is left is second order in the tilt (small-angle inversion, thrust direction).
TEST(ControllerStep, ModelFeedforwardAloneFliesTheReference) {
  using K = TrajectoryTerm::Kind;
  Trajectory tr;
  tr.axis[kAxisX].terms = {TrajectoryTerm{K::kSine, 0.6, 0, 0.5, 0}};
  tr.axis[kAxisY].terms = {TrajectoryTerm{K::kCosine, 0.6, 0, 0.5, 0}};
  tr.axis[kAxisZ].terms = {TrajectoryTerm{K::kSine, 0.2, 0, 0.5, 0.3}, TrajectoryTerm{K::kRamp, 0.1, 0, 0, 0}};
  const PlantParams plant;
  const auto zero = Gains(0, 0, 0);
  const double dt = 1e-3, duration = 5.0;
  auto drift = [&](Feedforward ff) {
    ControllerOptions opt;
    opt.feedforward = ff;
    const ControlSetpoint r0 = ReferenceAt(tr, 0.0);
    // The trim at t = 0: what the model feed-forward asks for, so both runs start alike.
    const double d = plant.drag_x / plant.mass_kg;
    const double ux = r0.acc[0] + d * r0.vel[0], uy = r0.acc[1] + d * r0.vel[1];
    const double dux = r0.jerk[0] + d * r0.acc[0], duy = r0.jerk[1] + d * r0.acc[1];
    State x{};
    for (int a = 0; a < 3; ++a) {
      x[kX + a] = r0.pos[a];
      x[kVx + a] = r0.vel[a];
    }
    x[kTheta] = ux / plant.gravity;
    x[kPhi] = -uy / plant.gravity;
    const double phi_dot = -duy / plant.gravity, theta_dot = dux / plant.gravity;
    x[kP] = phi_dot;  // body rates of these Euler rates at zero yaw rate
    x[kQ] = std::cos(x[kPhi]) * theta_dot;
    x[kR] = -std::sin(x[kPhi]) * theta_dot;
    double worst = 0;
    const bool flew = FlyScalar(
        zero, plant, opt, dt, static_cast<int>(duration / dt), [&](double t) { return ReferenceAt(tr, t); },
        [&](double t, const State& s, const ControllerState&) {
          const ControlSetpoint r = ReferenceAt(tr, t);
          for (int a = 0; a < 3; ++a) worst = std::max(worst, std::abs(s[kX + a] - r.pos[a]));
        },
        x);
    EXPECT_TRUE(flew);
    return worst;
  };
  const double model = drift(Feedforward::kModel), reference = drift(Feedforward::kReference);
  std::printf("largest position error over %.0f s with the gains at zero: model %.4g m, reference %.4g m\n",
              duration, model, reference);
  EXPECT_LT(model, 0.02);
  EXPECT_GT(reference, 0.5);
}

}  // namespace
}  // namespace quadsim
