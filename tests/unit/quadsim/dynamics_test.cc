// The rotors' lag, the measurement delay and the low-pass filters (plant_impl.h, sensing_impl.h,
// cascade.h), each against its analytic response, and the kernel that flies them against the
// scalar flight, bit for bit.
#include <gtest/gtest.h>

#include <cmath>

#include "../test_util.h"
#include "quadsim/evaluate.h"
#include "quadsim/sim_kernel.h"

namespace quadsim {
namespace {

Params Documented() {
  return TuningSpace::Preset("nlpid-gains").Expand(
      testutil::ReadParameterFile(TUNER_SOURCE_DIR "/deploy/params/helical-nlpid-gains.txt"));
}

// The amplitude at frequency f_hz of y sampled every period_s, fitted over its last 2,500 samples
// (a whole number of periods of every frequency used here), after the filter's transient.
double AmplitudeAt(const std::vector<double>& y, double f_hz, double period_s) {
  const size_t n = 2500, k0 = y.size() - n;
  double s = 0, c = 0;
  for (size_t k = k0; k < y.size(); ++k) {
    const double ph = 2 * M_PI * f_hz * static_cast<double>(k) * period_s;
    s += y[k] * std::sin(ph);
    c += y[k] * std::cos(ph);
  }
  return 2.0 / n * std::hypot(s, c);
}

TEST(Dynamics, ARotorReaches63PercentOfAStepAtOneTimeConstantEachWay) {
  PlantParams p;
  p.motor_tau_up_s = 0.0125;  // PX4's x500 model.sdf: timeConstantUp / timeConstantDown
  p.motor_tau_down_s = 0.025;
  const double dt = 1e-4;
  const impl::MotorConsts mc(p, dt);
  ASSERT_TRUE(mc.on);
  // Up: 400 -> 800 rad/s; after tau_up the rotor has covered 1 - 1/e of the step.
  double w[4] = {400, 400, 400, 400}, cmd[4] = {800, 800, 800, 800};
  for (int k = 0; k < static_cast<int>(std::lround(p.motor_tau_up_s / dt)); ++k) impl::MotorStep<double>(mc, 4, cmd, w);
  EXPECT_NEAR((w[0] - 400) / 400, 1 - std::exp(-1.0), 1e-9);
  EXPECT_NEAR((w[0] - 400) / 400, 0.632, 1e-3);
  // Down: 800 -> 400 with tau_down.
  double v[4] = {800, 800, 800, 800}, down[4] = {400, 400, 400, 400};
  for (int k = 0; k < static_cast<int>(std::lround(p.motor_tau_down_s / dt)); ++k) impl::MotorStep<double>(mc, 4, down, v);
  EXPECT_NEAR((800 - v[0]) / 400, 1 - std::exp(-1.0), 1e-9);
  // No lag: the rotors are at the command at once, and the option is off.
  EXPECT_FALSE(impl::MotorConsts(PlantParams{}, dt).on);
}

TEST(Dynamics, TheMeasurementDelayIsAnExactShiftOfWholePeriods) {
  ControllerOptions co;
  co.delay_periods = 3;
  impl::SensorChain<double> chain(co, 4e-3);
  std::vector<std::array<double, 12>> in, out;
  for (int j = 0; j < 40; ++j) {
    std::array<double, 12> raw, seen;
    for (int i = 0; i < 12; ++i) raw[i] = std::sin(0.37 * j + i) + 0.01 * i * j;
    chain.Sample(raw.data(), seen.data());
    in.push_back(raw);
    out.push_back(seen);
  }
  for (int j = 0; j < 40; ++j) {
    // Before the first sample is three periods old the chain holds the first sample.
    const auto& expected = in[static_cast<size_t>(std::max(0, j - 3))];
    for (int i = 0; i < 12; ++i) EXPECT_EQ(out[j][i], expected[i]) << "update " << j << " state " << i;
  }
}

TEST(Dynamics, EachLowPassIsMinus3dBAtItsCutOffAndPassesDC) {
  const double period = 1.0 / 250;  // a 250 Hz control loop
  for (double fc : {2.0, 20.0, 80.0}) {
    const impl::LowPass f(fc, period);
    // A sine exactly at the cut-off.
    std::vector<double> y;
    double xp = 0, yy = 0;
    for (int k = 0; k < 10000; ++k) y.push_back(f.Step(std::sin(2 * M_PI * fc * k * period), &xp, &yy));
    EXPECT_NEAR(AmplitudeAt(y, fc, period), 1 / std::sqrt(2.0), 0.01 / std::sqrt(2.0)) << fc << " Hz";
    // A constant passes (to rounding).
    double xp2 = 3, yy2 = 3;
    for (int k = 0; k < 100; ++k) EXPECT_NEAR(f.Step(3.0, &xp2, &yy2), 3.0, 1e-13);
  }
  // Through the sensor chain: the estimator filters position, velocity and attitude, the gyro's the
  // rates, each with its own cut-off.
  ControllerOptions co;
  co.estimator_cutoff_hz = 5;
  co.rate_cutoff_hz = 50;
  impl::SensorChain<double> chain(co, period);
  std::vector<double> pos, rate;
  for (int k = 0; k < 20000; ++k) {
    std::array<double, 12> raw{}, seen{};
    raw[0] = std::sin(2 * M_PI * 5 * k * period);
    raw[9] = std::sin(2 * M_PI * 50 * k * period);
    chain.Sample(raw.data(), seen.data());
    pos.push_back(seen[0]);
    rate.push_back(seen[9]);
  }
  EXPECT_NEAR(AmplitudeAt(pos, 5, period), 1 / std::sqrt(2.0), 0.01 / std::sqrt(2.0));
  EXPECT_NEAR(AmplitudeAt(rate, 50, period), 1 / std::sqrt(2.0), 0.01 / std::sqrt(2.0));
}

TEST(Dynamics, TheDTermLowPassActsOnTheControllersErrorRate) {
  // Only the x channel's D gain: U_x = K_D * filtered (v_ref - v). A sinusoidal velocity at the
  // cut-off gives |U_x| = K_D A / sqrt 2.
  Params p{};
  for (int c = 0; c < kNumChannels; ++c) {
    for (int j = 0; j < 3; ++j) p[IndexAlpha(c, j)] = 1.0;
  }
  p[IndexK1(kChX, 1)] = 2.0;
  ControllerOptions co;
  co.d_cutoff_hz = 30;
  const double period = 1.0 / 500;
  ControllerState st;
  std::vector<double> u;
  for (int k = 0; k < 20000; ++k) {
    State meas{};
    meas[kVx] = std::sin(2 * M_PI * 30 * k * period);
    u.push_back(ControllerStep(p, PlantParams{}, co, period, ControlSetpoint{}, meas, false, &st).u[kChX]);
  }
  EXPECT_NEAR(AmplitudeAt(u, 30, period), 2.0 / std::sqrt(2.0), 0.01 * 2.0 / std::sqrt(2.0));
}

Scenario Realistic() {
  Scenario sc = PresetScenario("helical");
  sc.t_final_s = 30;
  sc.plant.motor_tau_up_s = 0.0125;
  sc.plant.motor_tau_down_s = 0.025;
  sc.plant.rotor_speed_min = 100;
  sc.controller.control_divider = 4;  // 250 Hz
  sc.controller.delay_periods = 1;
  sc.controller.estimator_cutoff_hz = 30;
  sc.controller.rate_cutoff_hz = 60;
  sc.controller.d_cutoff_hz = 40;
  return sc;
}

TEST(Dynamics, TheKernelFliesThemBitForBitAsTheScalarFlightOnEveryBuildAndLane) {
  const Scenario sc = Realistic();
  const auto ps = Prepare(sc);
  const Params p = Documented();
  DetailedResult d = EvaluateDetailed(*ps, p, true);
  ASSERT_EQ(d.metrics.status, SimStatus::kOk);
  // The scalar flight (which the stability analysis flies) visits the same states.
  size_t k = 0;
  bool same = true;
  FlyScalar(p, sc.plant, sc.controller, sc.dt_s, sc.NumSteps(), [&](double t) { return ReferenceAt(sc.trajectory, t); },
            [&](double, const State& x, const ControllerState&) {
              if (k < d.trace.size()) {
                for (int i = 0; i < 12; ++i) same = same && x[i] == d.trace[k].state[i];
              }
              ++k;
            });
  EXPECT_TRUE(same);
  EXPECT_EQ(k, d.trace.size());
  // Every build of the batch, with the candidate in every lane position among others.
  Params other = p;
  other[IndexK1(kChZ, 0)] *= 1.1;
  std::vector<Params> batch;
  for (int i = 0; i < 9; ++i) batch.push_back(i % 3 == 1 ? p : other);
  const Metrics lone = EvaluateScalar(*ps, p);
  EXPECT_EQ(lone.f, d.metrics.f);
  for (const char* build : {"baseline", "avx2", "avx512"}) {
    std::vector<Metrics> m;
    try {
      m = EvaluateBatchWith(build, *ps, batch);
    } catch (const std::invalid_argument&) {
      continue;  // this CPU lacks the build
    }
    for (size_t i = 1; i < batch.size(); i += 3) EXPECT_EQ(m[i].f, lone.f) << build << " lane " << i;
  }
}

TEST(Dynamics, OffTheyChangeNoBitAndOnTheyChangeTheFlight) {
  Scenario sc = PresetScenario("helical");
  sc.t_final_s = 30;
  const Params p = Documented();
  const double nominal = EvaluateOne(*Prepare(sc), p).f;
  // Explicit zeros are the defaults.
  Scenario zeros = sc;
  zeros.plant.motor_tau_up_s = zeros.plant.motor_tau_down_s = 0;
  zeros.controller.delay_periods = 0;
  zeros.controller.d_cutoff_hz = 0;
  EXPECT_EQ(EvaluateOne(*Prepare(zeros), p).f, nominal);
  // Each one alone moves f.
  auto with = [&](auto change) {
    Scenario s = sc;
    change(s);
    return EvaluateOne(*Prepare(s), p).f;
  };
  EXPECT_NE(with([](Scenario& s) { s.plant.motor_tau_up_s = s.plant.motor_tau_down_s = 0.02; }), nominal);
  EXPECT_NE(with([](Scenario& s) { s.controller.delay_periods = 2; }), nominal);
  EXPECT_NE(with([](Scenario& s) { s.controller.estimator_cutoff_hz = 20; }), nominal);
  EXPECT_NE(with([](Scenario& s) { s.controller.rate_cutoff_hz = 40; }), nominal);
  EXPECT_NE(with([](Scenario& s) { s.controller.d_cutoff_hz = 40; }), nominal);
  EXPECT_NE(with([](Scenario& s) { s.plant.rotor_speed_min = 615; }), nominal);
}

TEST(Dynamics, BadValuesAreRefusedNamingTheFieldAndTheValue) {
  auto message = [](auto change) {
    Scenario s = PresetScenario("helical");
    change(s);
    try {
      s.Validate();
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message([](Scenario& s) { s.plant.motor_tau_up_s = -0.01; }).find("plant.motor_tau_up_s"), std::string::npos);
  EXPECT_NE(message([](Scenario& s) { s.plant.rotor_speed_min = 2000; }).find("plant.rotor_speed_min"), std::string::npos);
  EXPECT_NE(message([](Scenario& s) { s.controller.delay_periods = 51; }).find("controller.delay_periods"),
            std::string::npos);
  // 1 kHz control: Nyquist is 500 Hz.
  const std::string nyq = message([](Scenario& s) { s.controller.d_cutoff_hz = 500; });
  EXPECT_NE(nyq.find("controller.d_cutoff_hz 500 Hz"), std::string::npos) << nyq;
  EXPECT_NE(nyq.find("Nyquist frequency 500 Hz"), std::string::npos) << nyq;
  EXPECT_NE(message([](Scenario& s) { s.controller.rate_cutoff_hz = NAN; }).find("controller.rate_cutoff_hz"),
            std::string::npos);
}

}  // namespace
}  // namespace quadsim
