// Rotor layouts and airframe presets (plant.h): each mixer produces the wrench it is asked for
// inside its limits, the allocation path agrees with eq. 8 on spec §2's "+", and the presets are
// the numbers of their sources.
#include <gtest/gtest.h>

#include <cmath>

#include "../test_util.h"
#include "quadsim/evaluate.h"

namespace quadsim {
namespace {

Params Documented() {
  return TuningSpace::Preset("nlpid-gains").Expand(
      testutil::ReadParameterFile(TUNER_SOURCE_DIR "/deploy/params/helical-nlpid-gains.txt"));
}

PlantParams WithFrame(Frame f) {
  PlantParams p;
  p.frame = f;
  return p;
}

// The "+" layout given rotor by rotor: the same plant, mixed through the allocation matrix.
PlantParams PlusAsRotors() {
  PlantParams p;
  Rotor r[kMaxRotors];
  const int n = p.Layout(r);
  p.rotors.assign(r, r + n);
  return p;
}

TEST(Frames, EachLayoutProducesTheWrenchAskedForInsideItsLimits) {
  const double ft = 5.0;
  const std::array<double, 3> tau = {0.02, -0.015, 0.004};
  for (const PlantParams& p : {PlantParams{}, WithFrame(Frame::kQuadX), WithFrame(Frame::kHexX), PlusAsRotors()}) {
    SCOPED_TRACE(std::string(FrameName(p.frame)) + (p.rotors.empty() ? "" : " as rotors"));
    p.Validate();
    const MixerOutput m = Mix(p, ft, tau);
    EXPECT_FALSE(m.saturated);
    EXPECT_NEAR(m.thrust_N, ft, 1e-12);
    for (int a = 0; a < 3; ++a) EXPECT_NEAR(m.torque_B[a], tau[a], 1e-12);
    double thrust;
    std::array<double, 3> torque;
    RotorsToWrench(p, m.rotor_speed, &thrust, &torque);
    EXPECT_NEAR(thrust, ft, 1e-12);
    for (int a = 0; a < 3; ++a) EXPECT_NEAR(torque[a], tau[a], 1e-12);
  }
  EXPECT_EQ(WithFrame(Frame::kHexX).NumRotors(), 6);
  EXPECT_EQ(WithFrame(Frame::kQuadX).NumRotors(), 4);
}

TEST(Frames, TheAllocationPathFliesSpecPlusAsEquationEightDoes) {
  // The same "+" plant through eq. 8's closed form and through its allocation matrix: the two
  // differ by rounding only.
  Scenario a = PresetScenario("helical");
  a.t_final_s = 20;
  Scenario b = a;
  b.plant = PlusAsRotors();
  const Params p = Documented();
  const Metrics ma = EvaluateOne(*Prepare(a), p), mb = EvaluateOne(*Prepare(b), p);
  EXPECT_NEAR(mb.f, ma.f, 1e-9 * ma.f);
  EXPECT_NEAR(mb.energy, ma.energy, 1e-9 * ma.energy);
}

TEST(Frames, AnXQuadHasMoreRollAuthorityThanAPlusAndSaturatesHonestly) {
  // Two rotors at l / sqrt(2) on each side of an x quad lift a roll: at most sqrt(2) l b Omega_max^2,
  // where the "+" quad has one rotor a side at l, l b Omega_max^2.
  const PlantParams plus, x = WithFrame(Frame::kQuadX);
  const MixerOutput mp = Mix(plus, plus.mass_kg * plus.gravity, {1.0, 0, 0});
  const MixerOutput mx = Mix(x, x.mass_kg * x.gravity, {1.0, 0, 0});
  EXPECT_TRUE(mp.saturated);
  EXPECT_TRUE(mx.saturated);
  EXPECT_GT(mx.torque_B[0], mp.torque_B[0]);
  // What saturated rotors give is what the plant gets: the wrench of the clamped speeds.
  double thrust;
  std::array<double, 3> torque;
  RotorsToWrench(x, mx.rotor_speed, &thrust, &torque);
  EXPECT_NEAR(torque[0], mx.torque_B[0], 1e-12);
  EXPECT_NEAR(thrust, mx.thrust_N, 1e-12);
}

TEST(Frames, AHexarotorHoversOnSixEqualRotorsAndTheHoverEnergyIsZero) {
  const PlantParams hex = WithFrame(Frame::kHexX);
  const auto w = hex.HoverRotorSpeeds();
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(w[i], std::sqrt(hex.mass_kg * hex.gravity / (6 * hex.thrust_coeff)), 1e-9);
  EXPECT_NEAR(hex.MaxThrust(), 6 * hex.thrust_coeff * hex.rotor_speed_max * hex.rotor_speed_max, 1e-12);
  // Hovering at the origin with the reference there: the rotors stay at their hover speeds, so
  // the control energy (spec §6, per rotor against its own hover speed) stays ~0.
  Scenario sc;
  sc.t_final_s = 2;
  sc.plant = hex;
  const Metrics m = EvaluateOne(*Prepare(sc), Documented());
  EXPECT_EQ(m.status, SimStatus::kOk);
  EXPECT_LT(m.energy, 1e-12);
}

TEST(Frames, ALayoutThatCannotRollIsRefusedAtValidation) {
  PlantParams p;
  // Four rotors on the x axis: no roll torque at all.
  p.rotors = {{0.2, 0, 3e-6, 1e-7, 1}, {0.1, 0, 3e-6, 1e-7, -1}, {-0.1, 0, 3e-6, 1e-7, 1}, {-0.2, 0, 3e-6, 1e-7, -1}};
  try {
    p.Validate();
    FAIL() << "a singular layout was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("allocation matrix is singular"), std::string::npos) << e.what();
  }
  p.rotors.resize(3);
  try {
    p.Validate();
    FAIL() << "three rotors were accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("plant.rotor: give 4 to 8 rotors"), std::string::npos) << e.what();
  }
}

TEST(Frames, ALayoutThatCannotBalanceItsWeightOrAnIdleAboveHoverIsRefused) {
  PlantParams p;
  // Every rotor ahead of the centre of mass: level hover would need a negative squared speed.
  p.rotors = {{0.3, 0.2, 3e-6, 1e-7, 1}, {0.1, 0.2, 3e-6, 1e-7, -1}, {0.3, -0.2, 3e-6, 1e-7, -1}, {0.1, -0.2, 3e-6, 1e-7, 1}};
  p.Validate();  // it can produce every wrench...
  try {
    p.RequireHoverAuthority();  // ...but not hover
    FAIL() << "accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("a negative squared speed"), std::string::npos) << e.what();
  }
  PlantParams idle;
  idle.rotor_speed_min = 700;  // hover is at 620.6 rad/s
  try {
    idle.RequireHoverAuthority();
    FAIL() << "accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("rotor 1 (at x 0, y -0.225 m) would hover at 620.6"), std::string::npos) << e.what();
  }
}

// The flight controller's mixer inverts with the b it believes (ControllerModel::thrust_coeff):
// rotors 25 % weaker than it thinks give 80 % of the thrust it asks for, which the z integral must
// make up, so the flight changes; believing the true b changes no bit.
TEST(Frames, AMixerThatBelievesAnotherThrustCoefficientGetsWhatTheRotorsGive) {
  Scenario sc = PresetScenario("helical");
  sc.t_final_s = 20;
  const Params p = Documented();
  const double nominal = EvaluateOne(*Prepare(sc), p).f;
  Scenario same = sc;
  same.controller.model.thrust_coeff = sc.plant.thrust_coeff;
  EXPECT_EQ(EvaluateOne(*Prepare(same), p).f, nominal);
  Scenario weak = sc;
  weak.controller.model.thrust_coeff = sc.plant.thrust_coeff / 0.8;
  const Metrics m = EvaluateOne(*Prepare(weak), p);
  EXPECT_EQ(m.status, SimStatus::kOk);
  EXPECT_GT(m.f, nominal * 1.01);
  // The hover analysis sees the same authority: the z loop's gain falls by 0.8.
  EXPECT_NEAR(ThrustCoeffRatio(weak.plant, weak.controller), 0.8, 1e-15);
}

TEST(Airframes, ThePresetsAreTheirSourcesNumbers) {
  const PlantParams x500 = AirframePreset("x500");
  EXPECT_EQ(x500.frame, Frame::kQuadX);
  EXPECT_NEAR(x500.mass_kg, 2.0643, 1e-4);
  EXPECT_NEAR(x500.arm_m, 0.24607, 1e-5);  // rotors at (+-0.174, +-0.174) m
  EXPECT_NEAR(x500.HoverRotorSpeeds()[0], 769.6, 0.1);
  EXPECT_NEAR(x500.mass_kg * x500.gravity / x500.MaxThrust(), 0.592, 1e-3);
  EXPECT_EQ(x500.motor_tau_up_s, 0.0125);
  EXPECT_EQ(x500.motor_tau_down_s, 0.025);
  const PlantParams cf = AirframePreset("crazyflie");
  EXPECT_NEAR(cf.mass_kg, 0.027, 1e-12);
  EXPECT_NEAR(cf.mass_kg * cf.gravity / cf.MaxThrust(), 0.754, 1e-3);
  for (const PlantParams& p : {AirframePreset("paper"), x500, cf}) {
    p.Validate();
    p.RequireHoverAuthority();
  }
  EXPECT_THROW(AirframePreset("f450"), std::invalid_argument);
}

TEST(Airframes, TheDocumentedGainsFlyEveryAirframeBecauseTheCascadeScalesByItsModel) {
  // The NLPID outputs accelerations and the cascade multiplies them by the mass and inertias it
  // believes (spec §4), so one set of gains flies a 27 g and a 2 kg quad.
  for (const char* name : {"x500", "crazyflie"}) {
    Scenario sc = PresetScenario("helical");
    sc.t_final_s = 30;
    sc.plant = AirframePreset(name);
    const Metrics m = EvaluateOne(*Prepare(sc), Documented());
    EXPECT_EQ(m.status, SimStatus::kOk) << name;
    EXPECT_EQ(m.saturation_fraction, 0.0) << name;
  }
}

TEST(Airframes, EveryKernelBuildFliesAHexAndAnX500AsTheScalarPathBitForBit) {
  const Params p = Documented();
  Params other = p;
  other[IndexK1(kChPhi, 0)] *= 0.9;
  std::vector<Params> batch;
  for (int i = 0; i < 9; ++i) batch.push_back(i % 4 == 2 ? p : other);
  for (int k = 0; k < 2; ++k) {
    Scenario sc = PresetScenario("helical");
    sc.t_final_s = 20;
    sc.plant = k == 0 ? AirframePreset("x500") : WithFrame(Frame::kHexX);
    const auto ps = Prepare(sc);
    const Metrics lone = EvaluateScalar(*ps, p);
    for (const char* build : {"baseline", "avx2", "avx512"}) {
      std::vector<Metrics> m;
      try {
        m = EvaluateBatchWith(build, *ps, batch);
      } catch (const std::invalid_argument&) {
        continue;
      }
      for (size_t i = 2; i < batch.size(); i += 4) {
        EXPECT_EQ(m[i].f, lone.f) << build << " " << i;
        EXPECT_EQ(m[i].energy, lone.energy) << build << " " << i;
      }
    }
  }
}

}  // namespace
}  // namespace quadsim
