#include "quadsim/controller.h"

#include "quadsim/evaluate.h"
#include "quadsim/plant.h"
#include "quadsim/scenario.h"

#include <gtest/gtest.h>

#include <cmath>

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
// noise) reproduces the kernel's requested wrench bit for bit, with either anti-windup rule.
TEST(ControllerStep, ReplayReproducesTheKernelsCommands) {
  for (AntiWindup aw : {AntiWindup::kClamp, AntiWindup::kConditional}) {
    Scenario sc = PresetScenario("square");
    sc.t_final_s = 20;
    sc.controller.anti_windup = aw;
    sc.plant.rotor_speed_max = 700;  // saturate now and then so conditional integration acts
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

}  // namespace
}  // namespace quadsim
