#include "quadsim/plant.h"

#include <gtest/gtest.h>

#include <cmath>

namespace quadsim {
namespace {

PlantInput HoverInput(const PlantParams& p) {
  const double w = p.HoverRotorSpeed();
  PlantInput u;
  RotorsToWrench(p, {w, w, w, w}, &u.thrust_N, &u.torque_B);
  u.rotor_speed_sum = 0;
  return u;
}

TEST(Plant, HoverRotorSpeedMatchesSpec) {
  PlantParams p;
  EXPECT_NEAR(p.HoverRotorSpeed(), 620.6, 0.05);
}

TEST(Plant, HoverGivesZeroDerivative) {
  PlantParams p;
  State x{};
  const State d = Derivative(p, x, HoverInput(p));
  for (double v : d) EXPECT_NEAR(v, 0.0, 1e-12);
}

TEST(Plant, FreeFallWithoutDrag) {
  PlantParams p;
  p.drag_x = p.drag_y = p.drag_z = 0;
  State x{};
  PlantInput u;  // ft = 0
  const double dt = 1e-3;
  for (int k = 0; k < 2000; ++k) x = Rk4Step(p, x, u, dt);
  const double t = 2.0;
  EXPECT_NEAR(x[kZ], -0.5 * p.gravity * t * t, 1e-9);
  EXPECT_NEAR(x[kVz], -p.gravity * t, 1e-9);
  EXPECT_NEAR(x[kX], 0.0, 1e-15);
}

// A smooth trajectory: constant torques and a thrust above hover, integrated over 1 s.
State Integrate(double dt) {
  PlantParams p;
  PlantInput u = HoverInput(p);
  u.thrust_N *= 1.1;
  u.torque_B = {2e-4, -1e-4, 5e-5};
  u.rotor_speed_sum = 30;
  State x{};
  const int n = static_cast<int>(std::llround(1.0 / dt));
  for (int k = 0; k < n; ++k) x = Rk4Step(p, x, u, dt);
  return x;
}

TEST(Plant, Rk4IsFourthOrder) {
  const State ref = Integrate(1e-4);
  const State a = Integrate(2e-2), b = Integrate(1e-2);
  double ea = 0, eb = 0;
  for (int i = 0; i < 12; ++i) {
    ea += (a[i] - ref[i]) * (a[i] - ref[i]);
    eb += (b[i] - ref[i]) * (b[i] - ref[i]);
  }
  const double ratio = std::sqrt(ea / eb);
  EXPECT_GT(ratio, 14.0);
  EXPECT_LT(ratio, 18.0);
}

TEST(Plant, TorqueFreeRotationConservesMomentumAndEnergy) {
  PlantParams p;
  p.rotor_inertia = 0;
  p.drag_x = p.drag_y = p.drag_z = 0;
  p.gravity = 1e-300;  // irrelevant for rotation; keep translation quiet
  State x{};
  x[kP] = 1.2;
  x[kQ] = -0.7;
  x[kR] = 2.1;
  auto momentum = [&](const State& s) {
    const double hx = p.ixx * s[kP], hy = p.iyy * s[kQ], hz = p.izz * s[kR];
    return std::sqrt(hx * hx + hy * hy + hz * hz);
  };
  auto energy = [&](const State& s) {
    return 0.5 * (p.ixx * s[kP] * s[kP] + p.iyy * s[kQ] * s[kQ] + p.izz * s[kR] * s[kR]);
  };
  const double h0 = momentum(x), e0 = energy(x);
  PlantInput u;
  for (int k = 0; k < 5000; ++k) x = Rk4Step(p, x, u, 1e-3);
  EXPECT_NEAR(momentum(x), h0, 1e-9 * h0);
  EXPECT_NEAR(energy(x), e0, 1e-9 * e0);
}

TEST(Plant, MixerRoundTripsInsideLimits) {
  PlantParams p;
  const std::array<double, 3> tau = {1e-3, -2e-3, 5e-4};
  const double ft = 5.0;
  const MixerOutput m = Mix(p, ft, tau);
  EXPECT_FALSE(m.saturated);
  EXPECT_NEAR(m.thrust_N, ft, 1e-12);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(m.torque_B[i], tau[i], 1e-15);
  double ft2;
  std::array<double, 3> tau2;
  RotorsToWrench(p, m.rotor_speed, &ft2, &tau2);
  EXPECT_NEAR(ft2, ft, 1e-12);
  EXPECT_NEAR(m.rotor_speed_sum, m.rotor_speed[1] + m.rotor_speed[3] - m.rotor_speed[0] - m.rotor_speed[2], 1e-12);
}

TEST(Plant, MixerSaturatesAndReportsTheRealWrench) {
  PlantParams p;
  const MixerOutput m = Mix(p, 100.0, {0, 0, 0});  // beyond 4 b Omega_max^2 = 11.9 N
  EXPECT_TRUE(m.saturated);
  EXPECT_NEAR(m.thrust_N, 4 * p.thrust_coeff * p.rotor_speed_max * p.rotor_speed_max, 1e-9);
  for (int i = 0; i < 4; ++i) EXPECT_DOUBLE_EQ(m.rotor_speed[i], p.rotor_speed_max);
  const MixerOutput neg = Mix(p, 1.0, {1.0, 0, 0});  // asks for negative squared speeds
  EXPECT_TRUE(neg.saturated);
  for (double w : neg.rotor_speed) EXPECT_GE(w, 0.0);
}

TEST(Plant, RejectsNonPhysicalParameters) {
  PlantParams p;
  p.mass_kg = -1;
  try {
    p.Validate();
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("plant.mass_kg"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("-1"), std::string::npos);
  }
}

}  // namespace
}  // namespace quadsim
