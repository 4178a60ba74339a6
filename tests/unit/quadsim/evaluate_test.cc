#include "quadsim/evaluate.h"

#include <gtest/gtest.h>

#include "../test_util.h"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

namespace quadsim {
namespace {

// The parameter set documented in the README (deploy/params/helical-nlpid-gains.txt).
Params DocumentedParams() {
  return TuningSpace::Preset("nlpid-gains").Expand(
      testutil::ReadParameterFile(TUNER_SOURCE_DIR "/deploy/params/helical-nlpid-gains.txt"));
}

// Deliberately absurd: maximal gains with the wrong sign on the attitude rate terms.
Params AbsurdParams() {
  Params p = DocumentedParams();
  for (int c = 3; c < 6; ++c) {
    p[IndexK1(c, 0)] = 1e4;
    p[IndexK1(c, 1)] = -50;
  }
  return p;
}

bool SameBits(const Metrics& a, const Metrics& b) {
  return a.status == b.status && a.cause == b.cause && std::memcmp(&a.t_end_s, &b.t_end_s, 8) == 0 &&
         std::memcmp(a.itae.data(), b.itae.data(), sizeof a.itae) == 0 &&
         std::memcmp(&a.energy, &b.energy, 8) == 0 && std::memcmp(&a.f, &b.f, 8) == 0 &&
         std::memcmp(a.rms_error.data(), b.rms_error.data(), sizeof a.rms_error) == 0 &&
         std::memcmp(a.max_error.data(), b.max_error.data(), sizeof a.max_error) == 0 &&
         a.saturation_fraction == b.saturation_fraction &&
         std::memcmp(&a.max_overshoot_pct, &b.max_overshoot_pct, 8) == 0 &&
         std::memcmp(&a.max_settling_s, &b.max_settling_s, 8) == 0 &&
         std::memcmp(&a.peak_tilt_rad, &b.peak_tilt_rad, 8) == 0;
}

// The documented figure (README, docs/model.md) to the last bit: a refactoring of the kernel or of
// the controller that changes it changes every published number.
TEST(Evaluate, DocumentedFigureIsUnchangedToTheLastBit) {
  const Metrics m = EvaluateOne(*Prepare(PresetScenario("helical")), DocumentedParams());
  EXPECT_EQ(m.f, 77.201789242880466);
  EXPECT_EQ(m.itae[0], 4.2747000251711231);
}

// The kernel's on-the-fly transient metrics agree with StepMetrics computed from the trace.
TEST(Evaluate, TransientMetricsMatchTheStepSegments) {
  for (const char* preset : {"helical", "square"}) {
    const auto ps = Prepare(PresetScenario(preset));
    const DetailedResult r = EvaluateDetailed(*ps, DocumentedParams(), true);
    ASSERT_FALSE(r.steps.empty());
    double over = 0, settle = 0;
    for (const auto& s : r.steps) {
      over = std::max(over, s.overshoot_pct);
      settle = std::max(settle, s.settling_time_s < 0 ? s.t_end_s - s.t_start_s : s.settling_time_s);
    }
    EXPECT_NEAR(r.metrics.max_overshoot_pct, over, 1e-9) << preset;
    EXPECT_NEAR(r.metrics.max_settling_s, settle, 1e-9) << preset;
    double tilt = 0;
    for (const auto& row : r.trace) tilt = std::max({tilt, std::abs(row.state[kPhi]), std::abs(row.state[kTheta])});
    EXPECT_EQ(r.metrics.peak_tilt_rad, tilt);
    EXPECT_GT(over, 1.0);
  }
}

// Step terms before the start or long after the end of the flight (found by tests/fuzz,
// regressions/scenario_text/step-before-start): before, StepMetrics read the trace before its
// first row, and the kernel converted t0 / dt past the range of int, so that a step 2^32 steps
// after the end was tracked as a segment that starts within the flight; and the segment before
// such a step lasted until it, so that an unsettled one counted a settling time longer than the
// flight.
TEST(Evaluate, StepsOutsideTheFlightAreSegmentsOfItsSteps) {
  using K = TrajectoryTerm::Kind;
  Scenario s;
  s.dt_s = 1.0 / 1024;  // exact: 4194305 s is 2^32 + 1024 steps
  s.t_final_s = 4;
  s.trajectory.axis[kAxisZ].terms = {{K::kStep, 1.0, 0.0, 0, 0}};
  const Metrics plain = EvaluateOne(*Prepare(s), DocumentedParams());
  Scenario late = s;
  late.trajectory.axis[kAxisZ].terms.push_back({K::kStep, 0.5, 4194305.0, 0, 0});
  // Beyond the horizon: the reference in flight is the same, and so is every metric.
  EXPECT_TRUE(SameBits(EvaluateOne(*Prepare(late), DocumentedParams()), plain));
  EXPECT_EQ(EvaluateDetailed(*Prepare(late), DocumentedParams(), true).steps.size(), 1u);

  Scenario early = s;
  early.trajectory.axis[kAxisZ].terms = {{K::kStep, 1.0, -0.5, 0, 0}, {K::kStep, -0.5, 2.0, 0, 0}};
  const DetailedResult r = EvaluateDetailed(*Prepare(early), DocumentedParams(), true);
  ASSERT_EQ(r.steps.size(), 2u);
  EXPECT_EQ(r.steps[0].t_start_s, -0.5);  // from the start of the flight, from rest at 0
  EXPECT_EQ(r.steps[0].from, 0.0);
  double over = 0, settle = 0;
  for (const auto& st : r.steps) {
    over = std::max(over, st.overshoot_pct);
    settle = std::max(settle, st.settling_time_s < 0 ? st.t_end_s - st.t_start_s : st.settling_time_s);
  }
  EXPECT_GT(settle, 0.0);
  // The kernel tracks both segments too.
  EXPECT_NEAR(r.metrics.max_overshoot_pct, over, 1e-9);
  EXPECT_NEAR(r.metrics.max_settling_s, settle, 1e-9);
}

TEST(Evaluate, DocumentedParametersTrackHelical) {
  const auto ps = Prepare(PresetScenario("helical"));
  const DetailedResult r = EvaluateDetailed(*ps, DocumentedParams(), true);
  ASSERT_EQ(r.metrics.status, SimStatus::kOk);
  ASSERT_EQ(r.steps.size(), 1u);  // x is a unit step at t = 0
  EXPECT_GT(r.steps[0].settling_time_s, 0.0);
  EXPECT_LT(r.steps[0].settling_time_s, 30.0);
  // After settling, x stays within 2 % of 1 m to the end.
  for (const TraceRow& row : r.trace) {
    if (row.t > r.steps[0].settling_time_s) {
      ASSERT_LE(std::abs(row.state[kX] - 1.0), 0.02) << row.t;
    }
  }
  EXPECT_LT(r.metrics.rms_error[kAxisY], 0.2);
  EXPECT_LT(r.metrics.rms_error[kAxisZ], 0.2);
  EXPECT_EQ(r.metrics.f, r.metrics.itae[0] + r.metrics.itae[1] + r.metrics.itae[2]);
}

// The model feed-forward on Case 1 (docs/model.md): once the start's transient has gone, the error
// on the sinusoids of y and z is what the gains leave of the drag and of the tilt's lag; with the
// model supplying both it is several times smaller.
TEST(Evaluate, ModelFeedforwardCutsTheTrackingErrorOnCase1) {
  auto late_rms = [](Feedforward ff, int axis) {
    Scenario sc = PresetScenario("helical");
    sc.controller.feedforward = ff;
    const DetailedResult r = EvaluateDetailed(*Prepare(sc), DocumentedParams(), true);
    EXPECT_EQ(r.metrics.status, SimStatus::kOk);
    double sum = 0;
    int n = 0;
    for (const TraceRow& row : r.trace) {
      if (row.t < 40) continue;
      sum += std::pow(row.ref[axis] - row.state[axis], 2);
      ++n;
    }
    return std::sqrt(sum / n);
  };
  for (int axis : {kAxisY, kAxisZ}) {
    const double reference = late_rms(Feedforward::kReference, axis), model = late_rms(Feedforward::kModel, axis);
    std::printf("axis %d, RMS error over [40, 100] s: reference %.3g m, model %.3g m\n", axis, reference, model);
    EXPECT_LT(model, reference / 3) << "axis " << axis;
  }
}

TEST(Evaluate, DocumentedParametersTrackSquare) {
  const auto ps = Prepare(PresetScenario("square"));
  const DetailedResult r = EvaluateDetailed(*ps, DocumentedParams(), false);
  ASSERT_EQ(r.metrics.status, SimStatus::kOk);
  ASSERT_EQ(r.steps.size(), 5u);  // x at 30 and 70 s, y at 10 and 50 s, z at 0 s
  for (const auto& s : r.steps) {
    EXPECT_GT(s.settling_time_s, 0.0) << "axis " << s.axis << " t0 " << s.t_start_s;
    EXPECT_LT(s.settling_time_s, 20.0) << "axis " << s.axis << " t0 " << s.t_start_s;
  }
}

TEST(Evaluate, AbsurdGainsDivergeWithGradedPenalty) {
  const auto ps = Prepare(PresetScenario("helical"));
  const Metrics m = EvaluateOne(*ps, AbsurdParams());
  ASSERT_EQ(m.status, SimStatus::kDiverged);
  EXPECT_NE(m.cause, DivergenceCause::kNone);
  EXPECT_LT(m.t_end_s, 100.0);
  EXPECT_DOUBLE_EQ(m.f, m.opi + 1e6 * (100.0 - m.t_end_s) / 100.0);
  EXPECT_TRUE(std::isfinite(m.f));
}

TEST(Evaluate, DivergingCandidateDoesNotDisturbItsBatch) {
  const auto ps = Prepare(PresetScenario("helical"));
  const Params good = DocumentedParams(), bad = AbsurdParams();
  Params other = good;
  other[IndexK1(kChZ, 0)] *= 0.8;
  const std::vector<Params> batch = {good, bad, other, good, bad, other};
  const std::vector<Metrics> m = EvaluateBatch(*ps, batch);
  EXPECT_TRUE(SameBits(m[0], EvaluateOne(*ps, good)));
  EXPECT_TRUE(SameBits(m[2], EvaluateOne(*ps, other)));
  EXPECT_TRUE(SameBits(m[1], EvaluateOne(*ps, bad)));
  EXPECT_TRUE(SameBits(m[3], m[0]));
  EXPECT_EQ(m[1].status, SimStatus::kDiverged);
  EXPECT_EQ(m[0].status, SimStatus::kOk);
}

TEST(Evaluate, BatchScalarAndBuildsAgreeBitForBit) {
  Scenario sc = PresetScenario("circular");
  sc.t_final_s = 20;
  sc.noise = PaperNoise(11);
  sc.wind = PaperWindPulses();
  sc.wind[0].start_s = 5;
  const auto ps = Prepare(sc);
  std::vector<Params> batch;
  const Params base = DocumentedParams();
  for (int i = 0; i < 7; ++i) {
    Params p = base;
    p[IndexK1(kChX, 0)] += 0.1 * i;
    if (i % 2) p[IndexAlpha(kChY, 0)] = 0.8 + 0.05 * i;  // exercises the |beta|^alpha path
    if (i == 5) p[IndexMu(kChPhi, 1)] = 0.0;
    batch.push_back(p);
  }
  const std::vector<Metrics> fast = EvaluateBatch(*ps, batch);
  const std::vector<Metrics> base_build = EvaluateBatchWith("baseline", *ps, batch);
  for (size_t i = 0; i < batch.size(); ++i) {
    EXPECT_TRUE(SameBits(fast[i], EvaluateScalar(*ps, batch[i]))) << i;
    EXPECT_TRUE(SameBits(fast[i], EvaluateOne(*ps, batch[i]))) << i;
    EXPECT_TRUE(SameBits(fast[i], base_build[i])) << i;
    EXPECT_TRUE(SameBits(fast[i], EvaluateDetailed(*ps, batch[i], false).metrics)) << i;
  }
  if (std::strcmp(KernelVariant(), "baseline") != 0) {
    const std::vector<Metrics> avx = EvaluateBatchWith("avx2", *ps, batch);
    for (size_t i = 0; i < batch.size(); ++i) EXPECT_TRUE(SameBits(avx[i], base_build[i])) << i;
  }
}

bool CpuHasAvx512() {
  return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
         __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512bw");
}

// Eight lanes in one AVX-512 register against four in AVX2, one at a time and the baseline
// build: every lane of every width gives the same bits, including lanes that diverge while their
// neighbours fly on, lanes on the |beta|^alpha path beside lanes on the alpha = 1 path, noise,
// wind and a control period longer than the step.
TEST(Evaluate, Avx512LanesAgreeBitForBitWithAvx2AndBaseline) {
  if (!CpuHasAvx512()) GTEST_SKIP() << "this CPU has no AVX-512 (F, DQ, VL, BW)";
  EXPECT_STREQ(KernelVariant(), "avx512");
  const Params good = DocumentedParams(), bad = AbsurdParams();
  for (int divider : {1, 3}) {
    Scenario sc = PresetScenario("square");
    sc.t_final_s = 15;
    sc.noise = PaperNoise(7);
    sc.wind = PaperWindPulses();
    sc.wind[0].start_s = 4;
    sc.controller.control_divider = divider;
    const auto ps = Prepare(sc);
    std::vector<Params> batch;
    for (int i = 0; i < 19; ++i) {  // two full chunks of eight and a short one of three
      Params p = i % 5 == 3 ? bad : good;
      p[IndexK1(kChZ, 0)] += 0.05 * i;
      if (i % 3 == 1) p[IndexAlpha(kChX, 1)] = 0.9 + 0.01 * i;
      if (i % 4 == 2) p[IndexK2(kChTheta, 0)] = 0.0;
      batch.push_back(p);
    }
    const std::vector<Metrics> wide = EvaluateBatchWith("avx512", *ps, batch);
    const std::vector<Metrics> avx2 = EvaluateBatchWith("avx2", *ps, batch);
    const std::vector<Metrics> base = EvaluateBatchWith("baseline", *ps, batch);
    const std::vector<Metrics> best = EvaluateBatch(*ps, batch);
    int diverged = 0;
    for (size_t i = 0; i < batch.size(); ++i) {
      EXPECT_TRUE(SameBits(wide[i], avx2[i])) << divider << " " << i;
      EXPECT_TRUE(SameBits(wide[i], base[i])) << divider << " " << i;
      EXPECT_TRUE(SameBits(wide[i], best[i])) << divider << " " << i;
      diverged += wide[i].status == SimStatus::kDiverged;
    }
    EXPECT_EQ(diverged, 4) << divider;  // the absurd candidates, and only they
  }
  // The documented figure through the eight-lane build.
  const auto helical = Prepare(PresetScenario("helical"));
  const std::vector<Metrics> m = EvaluateBatchWith("avx512", *helical, {good, bad});
  EXPECT_EQ(m[0].f, 77.201789242880466);
  EXPECT_EQ(m[1].status, SimStatus::kDiverged);
}

TEST(Evaluate, UnknownOrMissingKernelVariantIsRefusedByName) {
  const auto ps = Prepare(PresetScenario("helical"));
  const std::string unknown = testutil::ErrorOf([&] { EvaluateBatchWith("avx1024", *ps, {DocumentedParams()}); });
  EXPECT_NE(unknown.find("avx1024"), std::string::npos) << unknown;
  EXPECT_NE(unknown.find("avx512"), std::string::npos) << unknown;
  if (!CpuHasAvx512()) {
    const std::string missing = testutil::ErrorOf([&] { EvaluateBatchWith("avx512", *ps, {DocumentedParams()}); });
    EXPECT_NE(missing.find("avx512"), std::string::npos) << missing;
  }
}

TEST(Evaluate, RepeatRunsAreBitIdentical) {
  const auto ps = Prepare(PresetScenario("helical"));
  const Metrics a = EvaluateOne(*ps, DocumentedParams());
  const Metrics b = EvaluateOne(*Prepare(PresetScenario("helical")), DocumentedParams());
  EXPECT_TRUE(SameBits(a, b));
}

TEST(Evaluate, NoiseIsCommonToCandidatesAndFollowsTheSeed) {
  Scenario sc = PresetScenario("helical");
  sc.t_final_s = 10;
  sc.noise = PaperNoise(5);
  const auto a = Prepare(sc);
  const auto a2 = Prepare(sc);
  EXPECT_EQ(a->noise, a2->noise);
  ASSERT_FALSE(a->noise.empty());
  sc.noise.seed = 6;
  const auto b = Prepare(sc);
  EXPECT_NE(a->noise, b->noise);
  // Plausible standard deviation for the position group.
  double s2 = 0;
  int n = 0;
  for (size_t i = 0; i < a->noise.size(); i += 12) {
    s2 += a->noise[i] * a->noise[i];
    ++n;
  }
  EXPECT_NEAR(std::sqrt(s2 / n), 0.01, 0.001);
  const Metrics ma = EvaluateOne(*a, DocumentedParams()), mb = EvaluateOne(*b, DocumentedParams());
  EXPECT_NE(ma.f, mb.f);
  Scenario quiet = sc;
  quiet.noise = NoiseSpec{};
  EXPECT_NE(EvaluateOne(*Prepare(quiet), DocumentedParams()).f, ma.f);
}

TEST(Evaluate, WindPulseDisturbsTheVehicle) {
  Scenario sc = PresetScenario("square");
  sc.t_final_s = 40;
  const Metrics calm = EvaluateOne(*Prepare(sc), DocumentedParams());
  sc.wind = PaperWindPulses();
  const Metrics windy = EvaluateOne(*Prepare(sc), DocumentedParams());
  EXPECT_GT(windy.itae[kAxisX], calm.itae[kAxisX]);
}

TEST(Evaluate, ControlPeriodIsAnOption) {
  Scenario sc = PresetScenario("helical");
  sc.t_final_s = 20;
  sc.controller.control_divider = 5;
  const Metrics m = EvaluateOne(*Prepare(sc), DocumentedParams());
  EXPECT_EQ(m.status, SimStatus::kOk);
  sc.controller.control_divider = 1;
  EXPECT_NE(EvaluateOne(*Prepare(sc), DocumentedParams()).f, m.f);
}

using testutil::ErrorOf;

TEST(Evaluate, InvalidInputIsRejectedNamingFieldAndValue) {
  Scenario sc = PresetScenario("helical");
  sc.dt_s = 0;
  EXPECT_NE(ErrorOf([&] { Prepare(sc); }).find("dt_s"), std::string::npos);
  sc = PresetScenario("helical");
  sc.dt_s = -1e-3;
  EXPECT_NE(ErrorOf([&] { Prepare(sc); }).find("-0.001"), std::string::npos);
  sc = PresetScenario("helical");
  sc.t_final_s = 0;
  EXPECT_NE(ErrorOf([&] { Prepare(sc); }).find("t_final_s"), std::string::npos);
  sc = PresetScenario("helical");
  sc.t_final_s = NAN;
  EXPECT_NE(ErrorOf([&] { Prepare(sc); }).find("nan"), std::string::npos);
  EXPECT_NE(ErrorOf([] { PresetScenario("zigzag"); }).find("zigzag"), std::string::npos);
  EXPECT_NE(ErrorOf([] { TuningSpace::Preset("lqr"); }).find("lqr"), std::string::npos);

  const TuningSpace ts = TuningSpace::Preset("nlpid-gains");
  std::vector<double> v(36, 1.0);
  v[4] = NAN;
  const std::string nan_msg = ErrorOf([&] { ts.Expand(v); });
  EXPECT_NE(nan_msg.find("x.K31"), std::string::npos) << nan_msg;
  EXPECT_NE(nan_msg.find("nan"), std::string::npos) << nan_msg;
  const std::string len_msg = ErrorOf([&] { ParseParameterVector(ts, std::vector<double>(35, 1.0)); });
  EXPECT_NE(len_msg.find("35"), std::string::npos) << len_msg;

  TuningSpace bad = TuningSpace::Preset("nlpid-full");
  bad.SetBounds(IndexMu(kChTheta, 2), 5, 2);
  const std::string b_msg = ErrorOf([&] { bad.Validate(); });
  EXPECT_NE(b_msg.find("theta.mu3"), std::string::npos) << b_msg;
  EXPECT_NE(b_msg.find("5"), std::string::npos) << b_msg;
}

TEST(TuningSpace, PresetsHaveTheSpecifiedFreeParameters) {
  EXPECT_EQ(TuningSpace::Preset("nlpid-full").NumFree(), 72);
  EXPECT_EQ(TuningSpace::Preset("nlpid-gains").NumFree(), 36);
  const TuningSpace pid = TuningSpace::Preset("pid");
  EXPECT_EQ(pid.NumFree(), 18);
  const Params p = pid.Expand(std::vector<double>(18, 2.0));
  EXPECT_EQ(p[IndexK2(kChZ, 1)], 0.0);
  EXPECT_EQ(p[IndexAlpha(kChZ, 1)], 1.0);
  EXPECT_EQ(p[IndexK1(kChZ, 1)], 2.0);
  EXPECT_EQ(ParamName(IndexAlpha(kChPhi, 1)), "phi.alpha2");
  EXPECT_EQ(ParamIndex("psi.mu3"), 71);
  EXPECT_EQ(pid.Contract(p), std::vector<double>(18, 2.0));
}

}  // namespace
}  // namespace quadsim

namespace quadsim {
namespace {

// With a linear PD law on one angle (K_j2 = 0, alpha = 1, no integral), the inner loop of a pure
// pitch or yaw motion is exactly angle'' = Kp e - Kd angle' (the gyroscopic and cross terms vanish
// while the other two angles stay zero), a second-order system with omega_n = sqrt(Kp) and
// zeta = Kd / (2 sqrt(Kp)). The simulated step must show its closed-form rise time and overshoot.
TEST(Evaluate, AttitudeStepMatchesTheSecondOrderResponseOfALinearLoop) {
  const double kp = 100, kd = 10;  // omega_n 10 rad/s, zeta 0.5
  const double wn = std::sqrt(kp), zeta = kd / (2 * wn), wd = wn * std::sqrt(1 - zeta * zeta);
  const double analytic_overshoot = 100 * std::exp(-M_PI * zeta / std::sqrt(1 - zeta * zeta));
  // 10-90 % rise of y(t) = 1 - e^(-zeta wn t) (cos wd t + zeta / sqrt(1 - zeta^2) sin wd t).
  double t10 = -1, t90 = -1;
  for (double t = 0; t < 2 && t90 < 0; t += 1e-6) {
    const double y = 1 - std::exp(-zeta * wn * t) * (std::cos(wd * t) + zeta / std::sqrt(1 - zeta * zeta) * std::sin(wd * t));
    if (t10 < 0 && y >= 0.1) t10 = t;
    if (y >= 0.9) t90 = t;
  }
  const double analytic_rise = t90 - t10;
  Params p = DocumentedParams();
  for (int c : {kChTheta, kChPsi}) {
    for (int j = 0; j < 3; ++j) {
      p[IndexK2(c, j)] = 0;
      p[IndexAlpha(c, j)] = 1;
    }
    p[IndexK1(c, 0)] = kp;
    p[IndexK1(c, 1)] = kd;
    p[IndexK1(c, 2)] = 0;
  }
  for (int angle : {1, 2}) {
    const StepSegmentMetrics s = AttitudeStep(p, PlantParams{}, ControllerOptions{}, angle, 0.1);
    SCOPED_TRACE(angle);
    EXPECT_NEAR(s.overshoot_pct, analytic_overshoot, 0.3);  // 16.3 %
    EXPECT_NEAR(s.rise_time_s, analytic_rise, 0.01 * analytic_rise + 1e-3);
    EXPECT_GT(s.settling_time_s, 0);
    EXPECT_LT(s.settling_time_s, 1.5);
  }
  // An underdamped, then a heavily damped loop: the overshoot follows zeta.
  p[IndexK1(kChTheta, 1)] = 4;  // zeta 0.2: 52.7 %
  EXPECT_NEAR(AttitudeStep(p, PlantParams{}, ControllerOptions{}, 1, 0.1).overshoot_pct,
              100 * std::exp(-M_PI * 0.2 / std::sqrt(1 - 0.04)), 0.5);
  p[IndexK1(kChTheta, 1)] = 30;  // zeta 1.5: no overshoot
  EXPECT_LT(AttitudeStep(p, PlantParams{}, ControllerOptions{}, 1, 0.1).overshoot_pct, 0.01);
  // A tilt step beyond the clamp is refused, naming it.
  EXPECT_THROW(AttitudeStep(p, PlantParams{}, ControllerOptions{}, 0, 0.6), std::invalid_argument);
}

// MeasureStep on a sampled first-order response: its rise time is ln 9 tau and it settles into
// the 2 % band at ln 50 tau.
TEST(Evaluate, MeasureStepOfAFirstOrderResponse) {
  const double tau = 0.5, dt = 1e-3;
  std::vector<double> t, y;
  for (int k = 0; k < 10000; ++k) {
    t.push_back(5 + k * dt);
    y.push_back(2 - 3 * std::exp(-k * dt / tau));  // from -1 to 2, starting at t = 5
  }
  const StepSegmentMetrics m = MeasureStep(5, t, y, -1, 2, dt);
  EXPECT_NEAR(m.rise_time_s, std::log(9.0) * tau, 2 * dt);
  EXPECT_NEAR(m.settling_time_s, std::log(50.0) * tau, 2 * dt);
  EXPECT_EQ(m.overshoot_pct, 0);
  EXPECT_EQ(m.min, -1);
}

}  // namespace
}  // namespace quadsim
