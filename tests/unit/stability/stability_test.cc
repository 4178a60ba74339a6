#include "stability/closed_loop.h"
#include "stability/stability.h"

#include <gtest/gtest.h>

#include "../test_util.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <random>
#include <sstream>

#include "quadsim/evaluate.h"
#include "quadsim/scenario.h"
#include "stability/margins.h"
#include "stability_fixtures.h"

namespace stability {
namespace {

using namespace quadsim;
using namespace fixtures;

// Every eigenvalue of the hover linearisation is a root of one of the channel polynomials.
void ExpectEigenvaluesAreTheChannelRoots(const Scenario& sc, const Params& p, const LinearAnalysis& lin) {
  std::vector<std::complex<double>> roots;
  for (const auto& ch : ChannelPolynomials(sc, p)) {
    for (const auto& r : PolynomialRoots(ch.coefficients)) roots.push_back(r);
  }
  ASSERT_EQ(roots.size(), lin.eigenvalues.size());
  for (const auto& r : roots) {
    double best = INFINITY;
    for (const auto& l : lin.eigenvalues) best = std::min(best, std::abs(l - r));
    EXPECT_LT(best, 1e-5 * std::max(1.0, std::abs(r))) << r;
  }
}

TEST(Routh, CountsRightHalfPlaneRoots) {
  EXPECT_EQ(RouthRightHalfPlaneRoots({1, 6, 11, 6}), 0);             // (s+1)(s+2)(s+3)
  EXPECT_EQ(RouthRightHalfPlaneRoots({1, -2, -5, 6}), 2);            // (s-1)(s+2)(s-3)
  EXPECT_EQ(RouthRightHalfPlaneRoots({1, 1, 2, 8}), 2);              // s^3 + s^2 + 2s + 8
  EXPECT_EQ(RouthRightHalfPlaneRoots({1, 2, 3, 4, 5}), 2);           // classic textbook case
  EXPECT_EQ(RouthRightHalfPlaneRoots({1, 1, 1, 1}), 0);              // (s+1)(s^2+1): marginal
  EXPECT_EQ(RouthRightHalfPlaneRoots({1, 0, 3, 2}), 2);              // zero in the first column
  for (const auto& c : std::vector<std::vector<double>>{{1, 6, 11, 6}, {1, -2, -5, 6}, {1, 2, 3, 4, 5}}) {
    int rhp = 0;
    for (const auto& r : PolynomialRoots(c)) rhp += r.real() > 0;
    EXPECT_EQ(RouthRightHalfPlaneRoots(c), rhp);
  }
}

// At hover the 18-state linearisation decouples into the four channel blocks: their roots are its
// eigenvalues, so the exact linear test and the linearisation agree.
TEST(Linearisation, HoverEigenvaluesAreTheChannelPolynomialsRoots) {
  for (const Params& p : {CertifiedButUnstable(), TamePid(), DocumentedParams()}) {
    const Scenario sc = Hover();
    const LinearAnalysis lin = LinearizeAtHover(sc, p);
    EXPECT_EQ(lin.num_states, 18);
    ExpectEigenvaluesAreTheChannelRoots(sc, p, lin);
  }
}

TEST(Linearisation, IdleIntegratorsAreNotStates) {
  Params p = TamePid();
  p[IndexK1(kChZ, 2)] = 0;
  Scenario sc = Hover();
  sc.controller.integral_max[kChPsi] = 0;  // integral disabled
  const LinearAnalysis lin = LinearizeAtHover(sc, p);
  EXPECT_EQ(lin.num_states, 16);
  EXPECT_LT(lin.spectral_abscissa, 0);
  const auto ch = ChannelPolynomials(sc, p);
  EXPECT_EQ(ch[2].coefficients.size(), 3u);  // z without integrator: second order
  EXPECT_TRUE(ch[2].hurwitz);
}

TEST(Linearisation, TheoremOneCertifiesAnUnstableLoop) {
  const StabilityReport r = Analyze(Hover(), CertifiedButUnstable());
  for (const auto& c : r.sector) EXPECT_EQ(c.verdict, Certificate::kCertified);
  EXPECT_GT(r.hover.spectral_abscissa, 0.3);
  EXPECT_FALSE(r.channels[0].hurwitz);
  EXPECT_EQ(r.channels[0].rhp_roots, 2);
  EXPECT_TRUE(r.channels[2].hurwitz);
}

// Growth or decay rate of small perturbations fitted from a simulated trace: a line through the
// logarithm of the error's envelope (window maxima), over the windows where the error is small
// enough to be linear and large enough to be above rounding.
double FittedRate(const std::vector<TraceRow>& trace, double window_s, double t_from, double dt) {
  const int w = std::max(1, static_cast<int>(window_s / dt));
  std::vector<double> ts, ls;
  for (size_t k0 = 0; k0 + w <= trace.size(); k0 += w / 2) {  // half-overlapping windows
    double mx = 0;
    for (size_t k = k0; k < k0 + w; ++k) {
      const TraceRow& r = trace[k];
      double e2 = 0;
      for (int a = 0; a < 3; ++a) e2 += (r.state[a] - r.ref[a]) * (r.state[a] - r.ref[a]);
      e2 += r.state[kPhi] * r.state[kPhi] + r.state[kTheta] * r.state[kTheta];
      e2 += (r.state[kPsi] - r.ref[3]) * (r.state[kPsi] - r.ref[3]);
      mx = std::max(mx, std::sqrt(e2));
    }
    const double tc = trace[k0 + w / 2].t;
    if (tc < t_from || mx < 1e-11 || mx > 2e-2) continue;
    ts.push_back(tc);
    ls.push_back(std::log(mx));
  }
  EXPECT_GE(ts.size(), 4u) << "too few windows to fit";
  double mt = 0, ml = 0;
  for (size_t i = 0; i < ts.size(); ++i) {
    mt += ts[i];
    ml += ls[i];
  }
  mt /= ts.size();
  ml /= ts.size();
  double num = 0, den = 0;
  for (size_t i = 0; i < ts.size(); ++i) {
    num += (ts[i] - mt) * (ls[i] - ml);
    den += (ts[i] - mt) * (ts[i] - mt);
  }
  return num / den;
}

// The linearisation's spectral abscissa predicts what the simulation does to small perturbations:
// 1 mm steps on x, y, z and a 1 mrad yaw step, on stable and unstable parameter sets.
TEST(Linearisation, PredictedRatesMatchSimulatedTraces) {
  struct Case {
    const char* name;
    Params p;
  };
  for (const Case& c : {Case{"certified-but-unstable", CertifiedButUnstable()}, Case{"tame-pid", TamePid()},
                        Case{"documented", DocumentedParams()}}) {
    const Scenario sc = PerturbedHover(90);
    const LinearAnalysis lin = LinearizeAtHover(sc, c.p);
    const auto ps = Prepare(sc);
    const DetailedResult r = EvaluateDetailed(*ps, c.p, true);
    const std::complex<double> dom = lin.eigenvalues.front();
    const double period = std::abs(dom.imag()) > 1e-9 ? 2 * M_PI / std::abs(dom.imag()) : 1.0;
    const double window = std::max(0.5, period);
    const double fitted = FittedRate(r.trace, window, lin.spectral_abscissa > 0 ? 1.0 : 30.0, sc.dt_s);
    const double predicted = lin.spectral_abscissa;
    EXPECT_LE(std::abs(fitted - predicted), std::max(0.1 * std::abs(predicted), 0.02))
        << c.name << ": predicted " << predicted << " 1/s, fitted " << fitted << " 1/s";
    RecordProperty(std::string(c.name) + "_predicted", std::to_string(predicted));
    RecordProperty(std::string(c.name) + "_fitted", std::to_string(fitted));
    std::printf("%s: predicted %.4f 1/s (dominant %.4f%+.4fi), fitted %.4f 1/s\n", c.name, predicted, dom.real(), dom.imag(), fitted);
  }
}

// Why the example job's position loops are PD (docs/model.md, "Position integrals"): a weak y
// integrator on the shipped PD set adds a slow mode near -K_I / K_P (K = K_j1 + K_j2 / 2, the
// gains at zero error), so the hover margin of 0.02 1/s forbids 0 < K_I < about 0.02 K_P.
TEST(Linearisation, AWeakPositionIntegratorAddsASlowModeNearMinusKiOverKp) {
  const Scenario sc = Hover();
  const Params pd = ParseParameterVector(
      TuningSpace::Preset("nlpid-gains"),
      testutil::ReadParameterFile(TUNER_SOURCE_DIR "/deploy/params/helical-engineering.txt"));
  ASSERT_EQ(pd[IndexK1(kChY, 2)], 0.0);
  ASSERT_EQ(pd[IndexK2(kChY, 2)], 0.0);
  const double without = LinearizeAtHover(sc, pd).spectral_abscissa;
  ASSERT_LT(without, -0.03);
  const double kp = pd[IndexK1(kChY, 0)] + pd[IndexK2(kChY, 0)] / 2;
  for (const double ratio : {0.005, 0.01, 0.02}) {
    Params p = pd;
    p[IndexK1(kChY, 2)] = ratio * kp;
    const LinearAnalysis lin = LinearizeAtHover(sc, p);
    EXPECT_EQ(lin.num_states, LinearizeAtHover(sc, pd).num_states + 1);
    // The new mode is real, the slowest, and within 10 % of -K_I / K_P.
    EXPECT_NEAR(lin.spectral_abscissa, -ratio, 0.1 * ratio) << "K_I / K_P = " << ratio;
    EXPECT_NEAR(lin.eigenvalues.front().imag(), 0.0, 1e-9);
  }
}

TEST(Linearisation, AlongTheReferenceAndExactness) {
  const Scenario sc = PresetScenario("helical");
  LinearOptions opt;
  opt.reference_points = 11;
  const StabilityReport r = Analyze(sc, DocumentedParams(), opt);
  ASSERT_EQ(r.along_reference.size(), 11u);
  EXPECT_TRUE(r.exact);
  EXPECT_GE(r.worst_spectral_abscissa, r.hover.spectral_abscissa);
  EXPECT_LE(r.worst_min_damping_ratio, r.hover.min_damping_ratio);
  Params p = DocumentedParams();
  p[IndexAlpha(kChX, 0)] = 1.2;
  EXPECT_FALSE(Analyze(sc, p).exact);
}

// Frozen-time points along the reference: the linearisation at the reference's point at t* says
// how a small perturbation given there grows or decays. The simulation shows it as the difference
// between the flight with a tiny pulse of force and torque at t* and the same flight without it
// (identical bits before t*, so the difference is the perturbation's own response, far above
// rounding and far below the nonlinear range), on Case 1 and on Case 2 whose reference moves. The
// fit starts once the faster modes have died out, so that it measures the slowest.
TEST(Linearisation, FrozenPointsAlongTheReferencePredictSimulatedDecay) {
  struct Case {
    const char* name;
    Params p;
    const char* preset;
    double t_star;
  };
  for (const Case& c : {Case{"tame-pid", TamePid(), "helical", 10}, Case{"tame-pid", TamePid(), "circular", 25},
                        Case{"documented", DocumentedParams(), "helical", 10},
                        Case{"documented", DocumentedParams(), "circular", 25}}) {
    const Scenario nominal = PresetScenario(c.preset);
    Scenario pushed = nominal;
    WindPulse w;
    w.start_s = c.t_star;
    w.duration_s = 1.0;
    w.force_W = {2e-3, 2e-3, 2e-3};
    w.torque_B = {2e-6, 2e-6, 2e-6};
    pushed.wind = {w};
    const DetailedResult a = EvaluateDetailed(*Prepare(nominal), c.p, true);
    const DetailedResult b = EvaluateDetailed(*Prepare(pushed), c.p, true);
    ASSERT_EQ(a.metrics.status, SimStatus::kOk) << c.name;
    ASSERT_EQ(a.trace.size(), b.trace.size());
    // The perturbation's response as a trace whose "error" FittedRate measures.
    std::vector<TraceRow> diff(a.trace.size());
    for (size_t k = 0; k < a.trace.size(); ++k) {
      diff[k] = TraceRow{};
      diff[k].t = a.trace[k].t;
      for (int i = 0; i < 12; ++i) diff[k].state[i] = b.trace[k].state[i] - a.trace[k].state[i];
    }
    // What the product reports (the point on the reference), and the linearisation at the state and
    // integrators the flight really has there: on these references they agree, so the point on the
    // reference is representative of the flight.
    const LinearAnalysis lin = LinearizeAlongReference(nominal, c.p, c.t_star);
    const LinearAnalysis flown = LinearizeAlongFlight(nominal, c.p, c.t_star);
    EXPECT_NEAR(flown.spectral_abscissa, lin.spectral_abscissa, 0.005) << c.name << " on " << c.preset;
    const std::complex<double> dom = lin.eigenvalues.front();
    // The envelope's window: one period of the dominant mode when it oscillates, within [0.5, 10] s.
    const double period = std::abs(dom.imag()) > 1e-3 ? 2 * M_PI / std::abs(dom.imag()) : 1.0;
    // Fit after the faster modes have died out: from a few of the slowest mode's time constants
    // past the pulse (at most 20 s: the flight ends at 100 s).
    const double t_from = c.t_star + std::min(40.0, 3.0 / std::max(0.05, -lin.spectral_abscissa));
    const double fitted = FittedRate(diff, std::clamp(period, 0.5, 10.0), t_from, nominal.dt_s);
    const double predicted = lin.spectral_abscissa;
    EXPECT_LE(std::abs(fitted - predicted), std::max(0.1 * std::abs(predicted), 0.02))
        << c.name << " on " << c.preset << " at t = " << c.t_star << " s: predicted " << predicted
        << " 1/s, fitted " << fitted << " 1/s";
    std::printf("%s, %s at t = %.0f s: on the reference %.4f 1/s (along the flight %.4f), fitted %.4f 1/s\n",
                c.name, c.preset, c.t_star, predicted, flown.spectral_abscissa, fitted);
  }
}


// ---- the controller's own model (ControllerOptions::model) ----------------------------------

// A model equal to the plant is the plant: not one bit moves. A model that believes a lighter
// vehicle than the plant flies changes the flight.
TEST(ControllerModel, AModelEqualToThePlantChangesNoBitAndAMismatchChangesTheFlight) {
  Scenario sc = PresetScenario("square");
  sc.t_final_s = 20;
  const Params p = DocumentedParams();
  const double f = EvaluateOne(*Prepare(sc), p).f;
  Scenario same = sc;
  same.controller.model.mass_kg = sc.plant.mass_kg;
  same.controller.model.ixx = sc.plant.ixx;
  same.controller.model.drag_z = sc.plant.drag_z;
  EXPECT_EQ(EvaluateOne(*Prepare(same), p).f, f);
  Scenario payload = sc;  // 20 % heavier than the controller believes
  payload.plant.mass_kg = 1.2 * sc.plant.mass_kg;
  payload.controller.model.mass_kg = sc.plant.mass_kg;
  const double f_payload = EvaluateOne(*Prepare(payload), p).f;
  Scenario known = payload;  // the same payload, known to the controller
  known.controller.model = {};
  EXPECT_NE(f_payload, f);
  EXPECT_NE(f_payload, EvaluateOne(*Prepare(known), p).f);
  std::printf("square, 20 s: f %.4f; 20 %% payload unknown %.4f, known %.4f\n", f, f_payload,
              EvaluateOne(*Prepare(known), p).f);
}

// How the z integral rejects a steady unmodelled force. With the thrust law's mass m_model below
// the plant's m, holding height takes u_z = g (m / m_model - 1) from the NLPID. The integral
// supplies at most K_I i_max of it (the clamp); the rest comes from a steady error
// e = (u_z - K_I i_max) / K_P. So a clamp i_max >= u_z / K_I rejects the payload fully, and a
// smaller one leaves exactly that offset (docs/model.md, "The controller's own model").
TEST(ControllerModel, TheIntegralRejectsAnUnmodelledPayloadOnlyWithinItsClamp) {
  const Params p = TamePid();  // linear: z has K_P 4, K_D 4, K_I 1
  PlantParams plant;
  plant.mass_kg = 1.2 * 0.468;
  ControllerOptions co;
  co.model.mass_kg = 0.468;
  const double u_needed = plant.gravity * (plant.mass_kg / *co.model.mass_kg - 1);
  auto offset = [&](double i_max, const ControllerOptions& options) {
    ControllerOptions o = options;
    o.integral_max[kChZ] = i_max;
    State x0{};
    x0[kZ] = 1;
    double z = 0;
    const bool ok = FlyScalar(
        p, plant, o, 1e-3, 60000, [](double) { ControlSetpoint s; s.pos[2] = 1; return s; },
        [&](double, const State& s, const ControllerState&) { z = s[kZ]; }, x0);
    EXPECT_TRUE(ok);
    return 1 - z;  // how far below the setpoint it hovers
  };
  const double small_clamp = 1.0;  // K_I i_max = 1 m/s^2 of the 1.962 needed
  EXPECT_NEAR(offset(small_clamp, co), (u_needed - 1.0 * small_clamp) / 4.0, 1e-4);
  EXPECT_LT(std::abs(offset(2 * u_needed / 1.0, co)), 1e-4);  // a clamp sized from the payload
  EXPECT_LT(std::abs(offset(small_clamp, ControllerOptions{})), 1e-4);  // the payload known
  std::printf("20 %% payload: u_z needed %.4f m/s^2; offset %.4f m with i_max 1, %.2e m with i_max %.2f\n", u_needed,
              offset(small_clamp, co), offset(2 * u_needed, co), 2 * u_needed);
}

// The linear analysis knows the model too: the channels' gains act scaled by m_model / m (z) and
// I_model / I (attitude), and the hover it linearises at is the trim the z integral holds; the
// linearisation's eigenvalues are still the channel polynomials' roots.
TEST(ControllerModel, TheHoverAnalysisScalesTheGainsByWhatTheModelBelieves) {
  Scenario sc = Hover();
  sc.plant.mass_kg = 1.2 * 0.468;
  sc.plant.ixx = 1.3 * sc.plant.ixx;
  sc.controller.model.mass_kg = 0.468;
  sc.controller.model.ixx = 4.856e-3;
  const Params p = TamePid();
  const LinearAnalysis lin = LinearizeAtHover(sc, p);
  ExpectEigenvaluesAreTheChannelRoots(sc, p, lin);
  // And the model moved them: the same gains on the known plant have other roots.
  Scenario known = sc;
  known.controller.model = {};
  EXPECT_NE(LinearizeAtHover(known, p).spectral_abscissa, lin.spectral_abscissa);
}

// ---- margins at the plant input (stability/margins.h) ------------------------------------------

// The thrust loop at hover has a closed form: with the z channel's linear PID (K_P, K_D, K_I) and
// drag a = A / m, L(s) = (m_model / m) (K_D s^2 + K_P s + K_I) / (s^2 (s + a)). Its closed loop
// s^3 + (a + k K_D) s^2 + k K_P s + k K_I is stable (Routh) while (a + k K_D) K_P > K_I, so the gain
// may fall to k* = (K_I / K_P - a) / K_D; the phase margin follows from |L(j w_c)| = 1.
TEST(Margins, TheThrustLoopHasItsClosedFormMargins) {
  Params p = TamePid();
  p[IndexK1(kChZ, 2)] = 4;  // K_I = K_P: a finite downward gain margin
  Scenario sc = Hover();
  const double a = sc.plant.drag_z / sc.plant.mass_kg, kp = 4, kd = 4, ki = 4;
  const auto m = PlantInputMargins(sc, p);
  const LoopMargins& t = m[0];
  ASSERT_TRUE(t.closed_loop_stable);
  EXPECT_TRUE(std::isinf(t.gain_margin_up));
  const double k_star = (ki / kp - a) / kd;
  EXPECT_NEAR(t.gain_margin_down, 1.0 / k_star, 1e-6 / k_star);
  auto l = [&](double w) {
    const std::complex<double> s(0, w);
    return (kd * s * s + kp * s + ki) / (s * s * (s + a));
  };
  double lo = 1e-3, hi = 1e3;  // |L| falls through 1 once
  for (int i = 0; i < 200; ++i) {
    const double mid = std::sqrt(lo * hi);
    (std::abs(l(mid)) > 1 ? lo : hi) = mid;
  }
  const double wc = std::sqrt(lo * hi);
  EXPECT_NEAR(t.crossover_rad_s, wc, 1e-6 * wc);
  EXPECT_NEAR(t.phase_margin_deg, 180.0 - std::abs(std::arg(l(wc))) * 180.0 / M_PI, 1e-5);
  double ms = 0;
  for (int i = 0; i <= 3000; ++i) ms = std::max(ms, std::abs(1.0 / (1.0 + l(std::pow(10.0, -3 + 6.0 * i / 3000)))));
  EXPECT_NEAR(t.sensitivity_peak, ms, 1e-6 * ms);
  // A controller that believes a heavier vehicle has that much more loop gain.
  Scenario believes = sc;
  believes.controller.model.mass_kg = 2 * sc.plant.mass_kg;
  EXPECT_NEAR(PlantInputMargins(believes, p)[0].gain_margin_down, 2.0 / k_star, 1e-5);
}


// The thrust loop is decoupled from the others at hover, so the rotors' lag (here the same up and
// down) and a measurement delay enter it as the factors 1 / (1 + s tau) and exp(-s delay): its
// margins have the closed form of the test above times those factors. The delay is held by
// all-pass sections (closed_loop.h), which the figures must not show at these frequencies.
TEST(Margins, TheThrustLoopWithRotorLagAndDelayHasItsClosedFormMargins) {
  Params p = TamePid();
  p[IndexK1(kChZ, 2)] = 4;
  Scenario sc = Hover();
  sc.plant.motor_tau_up_s = sc.plant.motor_tau_down_s = 0.05;
  sc.controller.delay_periods = 30;  // 30 ms at 1 kHz (no hold: the controller runs every step)
  const double a = sc.plant.drag_z / sc.plant.mass_kg, kp = 4, kd = 4, ki = 4, tau = 0.05, delay = 0.03;
  auto l = [&](double w) {
    const std::complex<double> s(0, w);
    return (kd * s * s + kp * s + ki) / (s * s * (s + a)) / (1.0 + s * tau) * std::exp(-s * delay);
  };
  const LoopMargins t = PlantInputMargins(sc, p)[0];
  ASSERT_TRUE(t.closed_loop_stable);
  double lo = 1e-3, hi = 1e3;
  for (int i = 0; i < 200; ++i) {
    const double mid = std::sqrt(lo * hi);
    (std::abs(l(mid)) > 1 ? lo : hi) = mid;
  }
  const double wc = std::sqrt(lo * hi);
  EXPECT_NEAR(t.crossover_rad_s, wc, 1e-5 * wc);
  const double pm = 180.0 - std::abs(std::arg(l(wc))) * 180.0 / M_PI;
  EXPECT_NEAR(t.phase_margin_deg, pm, 0.01);
  EXPECT_NEAR(t.delay_margin_s, pm * M_PI / 180.0 / wc, 1e-3 * t.delay_margin_s);
  // Against the loop without them: the lag and the delay cost phase and delay margin.
  Scenario ideal = sc;
  ideal.plant.motor_tau_up_s = ideal.plant.motor_tau_down_s = 0;
  ideal.controller.delay_periods = 0;
  const LoopMargins t0 = PlantInputMargins(ideal, p)[0];
  EXPECT_LT(t.phase_margin_deg, t0.phase_margin_deg - 5);
  EXPECT_LT(t.delay_margin_s, t0.delay_margin_s - delay);
  double ms = 0;
  for (int i = 0; i <= 3000; ++i) ms = std::max(ms, std::abs(1.0 / (1.0 + l(std::pow(10.0, -3 + 6.0 * i / 3000)))));
  EXPECT_NEAR(t.sensitivity_peak, ms, 2e-3 * ms);
  // The report names what the linearisation holds.
  const StabilityReport r = Analyze(sc, p);
  ASSERT_EQ(r.dynamics.size(), 2u);
  EXPECT_EQ(r.dynamics[0], "motor lag 50 ms (the mean of up and down)");
  EXPECT_EQ(r.dynamics[1], "measurement delay 30 ms as 4 all-pass sections");
  EXPECT_EQ(r.hover.num_states, 12 + 6 + 4 + 12 * kDelaySections);
}

// A short delay puts the torque loops' phase crossover (where the margin up is) far above 1e3 rad/s:
// the margin is still found, and it is where the linearisation with that much more gain (a
// controller believing a k times larger inertia) turns unstable.
TEST(Margins, TheMarginUpOfAShortDelayIsFoundBeyondTheDefaultGrid) {
  const Params p = DocumentedParams();
  Scenario sc = Hover();
  sc.controller.delay_periods = 1;  // 1 ms
  const auto m = PlantInputMargins(sc, p);
  for (int u = 1; u < kNumPlantInputs; ++u) {
    const double k = m[u].gain_margin_up;
    ASSERT_TRUE(std::isfinite(k)) << PlantInputName(m[u].input);
    auto stable = [&](double factor) {
      Scenario s = sc;
      std::optional<double>* model[3] = {&s.controller.model.ixx, &s.controller.model.iyy, &s.controller.model.izz};
      const double inertia[3] = {s.plant.ixx, s.plant.iyy, s.plant.izz};
      *model[u - 1] = factor * inertia[u - 1];
      return LinearizeAtHover(s, p).Stable();
    };
    EXPECT_TRUE(stable(0.99 * k)) << PlantInputName(m[u].input) << " k " << k;
    EXPECT_FALSE(stable(1.01 * k)) << PlantInputName(m[u].input) << " k " << k;
  }
}

// The filters are states of the linearisation too: a D-term low-pass lowers the damping the
// D terms give, and the eigenvalues see it.
TEST(Stability, TheFiltersAndTheRotorLagAreStatesOfTheLinearisation) {
  const Params p = DocumentedParams();
  Scenario sc = Hover();
  const LinearAnalysis ideal = LinearizeAtHover(sc, p);
  sc.controller.d_cutoff_hz = 2;  // far into the loops' band
  sc.controller.estimator_cutoff_hz = 20;
  sc.controller.rate_cutoff_hz = 40;
  const LinearAnalysis filtered = LinearizeAtHover(sc, p);
  EXPECT_EQ(filtered.num_states, ideal.num_states + 12 + 6);
  EXPECT_NE(filtered.min_damping_ratio, ideal.min_damping_ratio);
  // Off, the linearisation is the spec's to the bit: the Jacobian of ClosedLoopDerivative (the
  // plant and the integrators alone) has the same eigenvalues.
  const Scenario spec = Hover();
  const std::vector<int> integ = ActingIntegrators(spec, p);
  const int n = 12 + static_cast<int>(integ.size());
  ASSERT_EQ(ideal.num_states, n);
  const ControlSetpoint sp{};
  Eigen::MatrixXd jac(n, n);
  for (int i = 0; i < n; ++i) {
    std::array<double, 12> xp{}, xm{};
    std::array<double, 6> ip{}, im{};
    const double h = 1e-6;
    if (i < 12) {
      xp[i] += h;
      xm[i] -= h;
    } else {
      ip[integ[i - 12]] += h;
      im[integ[i - 12]] -= h;
    }
    const auto dp = ClosedLoopDerivative(spec, p, sp, xp, ip), dm = ClosedLoopDerivative(spec, p, sp, xm, im);
    for (int r = 0; r < n; ++r) {
      const int row = r < 12 ? r : 12 + integ[r - 12];
      jac(r, i) = (dp[row] - dm[row]) / (2 * h);
    }
  }
  Eigen::EigenSolver<Eigen::MatrixXd> es(jac, false);
  double abscissa = -INFINITY;
  for (int i = 0; i < n; ++i) abscissa = std::max(abscissa, es.eigenvalues()[i].real());
  EXPECT_EQ(abscissa, ideal.spectral_abscissa);
}

}  // namespace
}  // namespace stability
