// The C reference of the cascade (deploy/controller-c) against the simulator's controller: both
// are replayed over the measured states that real simulations recorded, and every update's
// thrust, torques, NLPID outputs, errors and controller state must agree to 1e-12 (relative
// where a magnitude exceeds 1). The two differ only by the rounding of exp, pow, sin and cos.
#include "nlpid_cascade.h"

#include "quadsim/controller.h"
#include "quadsim/evaluate.h"
#include "quadsim/plant.h"
#include "quadsim/scenario.h"
#include "quadsim/tuning_space.h"

#include <gtest/gtest.h>

#include "../test_util.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

namespace quadsim {
namespace {

constexpr double kTolerance = 1e-12;

Params DocumentedParams() {
  return TuningSpace::Preset("nlpid-gains").Expand(
      testutil::ReadParameterFile(TUNER_SOURCE_DIR "/deploy/params/helical-nlpid-gains.txt"));
}

// The documented gains with every term made nonlinear: alpha != 1 and mu other than 1 (0 on
// some terms, where K = K_j1 + K_j2 / 2), K_j2 != 0 throughout.
Params NonlinearParams() {
  Params p = DocumentedParams();
  const double alpha[3] = {1.1, 0.95, 1.05};
  const double mu[3] = {2.0, 0.5, 0.0};
  for (int c = 0; c < kNumChannels; ++c) {
    for (int j = 0; j < 3; ++j) {
      p[IndexAlpha(c, j)] = alpha[(j + c) % 3];
      p[IndexMu(c, j)] = mu[(j + 2 * c) % 3];
      if (p[IndexK2(c, j)] == 0.0) p[IndexK2(c, j)] = 0.5;
    }
  }
  return p;
}

// The linear PID of the same gains (K_j2 = 0, alpha = 1): the path without exp and pow.
Params LinearParams() {
  Params p = DocumentedParams();
  for (int c = 0; c < kNumChannels; ++c) {
    for (int j = 0; j < 3; ++j) {
      p[IndexK1(c, j)] += 0.5 * p[IndexK2(c, j)];
      p[IndexK2(c, j)] = 0.0;
      p[IndexAlpha(c, j)] = 1.0;
    }
  }
  return p;
}

nlpid_cascade_config CConfig(const Scenario& sc) {
  nlpid_cascade_config cfg;
  cfg.mass_kg = sc.plant.mass_kg;
  cfg.gravity_m_s2 = sc.plant.gravity;
  cfg.inertia_kg_m2[0] = sc.plant.ixx;
  cfg.inertia_kg_m2[1] = sc.plant.iyy;
  cfg.inertia_kg_m2[2] = sc.plant.izz;
  cfg.tilt_max_rad = sc.controller.tilt_max_rad;
  for (int c = 0; c < kNumChannels; ++c) cfg.integral_max[c] = sc.controller.integral_max[c];
  cfg.anti_windup = sc.controller.anti_windup == AntiWindup::kConditional ? NLPID_ANTI_WINDUP_CONDITIONAL
                                                                          : NLPID_ANTI_WINDUP_CLAMP;
  cfg.dt_s = sc.dt_s * sc.controller.control_divider;
  cfg.feedforward = sc.controller.feedforward == Feedforward::kModel ? NLPID_FEEDFORWARD_MODEL
                                                                     : NLPID_FEEDFORWARD_REFERENCE;
  cfg.drag_per_mass[0] = sc.plant.drag_x / sc.plant.mass_kg;
  cfg.drag_per_mass[1] = sc.plant.drag_y / sc.plant.mass_kg;
  cfg.drag_per_mass[2] = sc.plant.drag_z / sc.plant.mass_kg;
  cfg.d_cutoff_hz = sc.controller.d_cutoff_hz;
  return cfg;
}

nlpid_setpoint CSetpoint(const ControlSetpoint& r) {
  nlpid_setpoint s;
  for (int a = 0; a < 3; ++a) {
    s.pos_m[a] = r.pos[a];
    s.vel_m_s[a] = r.vel[a];
    s.acc_m_s2[a] = r.acc[a];
    s.jerk_m_s3[a] = r.jerk[a];
    s.snap_m_s4[a] = r.snap[a];
  }
  s.yaw_rad = r.yaw;
  s.yaw_rate_rad_s = r.yaw_rate;
  s.yaw_acc_rad_s2 = r.yaw_acc;
  return s;
}

// |a - b| relative to max(1, |a|, |b|).
double ScaledDifference(double a, double b) {
  return std::abs(a - b) / std::max({1.0, std::abs(a), std::abs(b)});
}

struct Worst {
  double diff = 0;
  long update = -1;
  std::string what;
  void Note(double a, double b, long k, const char* name, int i) {
    const double d = ScaledDifference(a, b);
    if (d > diff || std::isnan(d)) {
      diff = std::isnan(d) ? std::numeric_limits<double>::infinity() : d;
      update = k;
      what = std::string(name) + "[" + std::to_string(i) + "] C++ " + std::to_string(a) + " C " +
             std::to_string(b);
    }
  }
};

struct ReplayResult {
  Worst worst;
  long updates = 0;
  long saturated_updates = 0;
  long tilt_clamped_updates = 0;
};

// Simulates `sc` under `p` and replays both controllers over the measured states of every
// control update (the true state of the trace plus the scenario's noise), feeding both the
// mixer's saturation flag of the C++ command. The C++ replay must reproduce the kernel's
// recorded demand bit for bit: that is what makes the states the simulator's own.
ReplayResult Replay(const Scenario& sc, const Params& p) {
  ReplayResult res;
  const auto ps = Prepare(sc);
  const DetailedResult r = EvaluateDetailed(*ps, p, true);
  EXPECT_EQ(r.metrics.status, SimStatus::kOk) << sc.name;
  EXPECT_EQ(r.trace.size(), static_cast<size_t>(ps->num_steps)) << sc.name;
  const int divider = sc.controller.control_divider;
  const double dt_ctrl = sc.dt_s * divider;
  const nlpid_cascade_config ccfg = CConfig(sc);
  nlpid_cascade_state cst;
  nlpid_cascade_reset(&cst);
  ControllerState st;
  bool saturated = Mix(sc.plant, 0.0, {0.0, 0.0, 0.0}).saturated;
  for (size_t k = 0; k < r.trace.size(); k += divider) {
    const double* nz = ps->noise.empty() ? nullptr : &ps->noise[(k / divider) * 12];
    std::array<double, 12> meas;
    for (int i = 0; i < 12; ++i) meas[i] = r.trace[k].state[i] + (nz != nullptr ? nz[i] : 0.0);
    const ControllerCommand c = ControllerStep(p, sc.plant, sc.controller, dt_ctrl, ps->ref[k], meas, saturated, &st);
    if (c.thrust_N != r.trace[k].demand[0] || c.torque_B[0] != r.trace[k].demand[1] ||
        c.torque_B[1] != r.trace[k].demand[2] || c.torque_B[2] != r.trace[k].demand[3]) {
      ADD_FAILURE() << sc.name << ": the C++ replay left the recorded run at step " << k;
      return res;
    }
    const nlpid_setpoint sp = CSetpoint(ps->ref[k]);
    nlpid_command cc;
    nlpid_cascade_step(p.data(), &ccfg, &sp, meas.data(), saturated ? 1 : 0, &cst, &cc);
    const long u = res.updates;
    res.worst.Note(c.thrust_N, cc.thrust_N, u, "thrust", 0);
    for (int a = 0; a < 3; ++a) {
      res.worst.Note(c.torque_B[a], cc.torque_Nm[a], u, "torque", a);
      res.worst.Note(st.attitude_ref[a], cst.attitude_ref_rad[a], u, "attitude_ref", a);
    }
    for (int ch = 0; ch < kNumChannels; ++ch) {
      res.worst.Note(c.u[ch], cc.u[ch], u, "u", ch);
      res.worst.Note(c.error[ch], cc.error[ch], u, "error", ch);
      res.worst.Note(st.integral[ch], cst.integral[ch], u, "integral", ch);
    }
    if (st.tilt_clamped != (cst.tilt_clamped != 0)) res.worst.Note(0, 1, u, "tilt_clamped", 0);
    res.tilt_clamped_updates += st.tilt_clamped;
    saturated = Mix(sc.plant, c.thrust_N, c.torque_B).saturated;
    res.saturated_updates += saturated;
    ++res.updates;
  }
  return res;
}

struct Case {
  std::string scenario;
  bool disturbed;  // paper noise and wind, rotors limited to 700 rad/s, controller every 2 steps
  double d_cutoff_hz = 0;  // the D-term low-pass
};

Scenario MakeScenario(const Case& c, AntiWindup aw, Feedforward ff) {
  Scenario sc = PresetScenario(c.scenario);
  if (c.disturbed) {
    sc.name += "+noise+saturation";
    sc.noise = PaperNoise(11);
    sc.wind = PaperWindPulses();
    sc.plant.rotor_speed_max = 680;  // hover is about 620 rad/s
    sc.controller.control_divider = 2;
  }
  if (c.d_cutoff_hz > 0) {
    sc.name += "+dterm-lowpass";
    sc.controller.d_cutoff_hz = c.d_cutoff_hz;
  }
  sc.controller.anti_windup = aw;
  sc.controller.feedforward = ff;
  return sc;
}

TEST(ControllerC, MatchesTheSimulatorsControllerOnRecordedRuns) {
  const std::vector<Case> cases = {{"square", false}, {"helical", false}, {"helical", true}, {"helical", true, 40}};
  const std::vector<std::pair<const char*, Params>> sets = {
      {"documented", DocumentedParams()}, {"nonlinear", NonlinearParams()}, {"linear", LinearParams()}};
  const std::vector<std::pair<AntiWindup, Feedforward>> options = {
      {AntiWindup::kClamp, Feedforward::kReference}, {AntiWindup::kConditional, Feedforward::kReference},
      {AntiWindup::kClamp, Feedforward::kModel}, {AntiWindup::kConditional, Feedforward::kModel}};
  double worst_overall = 0;
  for (const Case& cs : cases) {
    for (const auto& [aw, ff] : options) {
      for (const auto& [set_name, p] : sets) {
        const Scenario sc = MakeScenario(cs, aw, ff);
        SCOPED_TRACE(sc.name + " " + AntiWindupName(aw) + " " + FeedforwardName(ff) + " " + set_name);
        const ReplayResult r = Replay(sc, p);
        EXPECT_EQ(r.updates, sc.NumSteps() / sc.controller.control_divider);
        EXPECT_LE(r.worst.diff, kTolerance)
            << "update " << r.worst.update << ": " << r.worst.what;
        if (cs.disturbed) {
          EXPECT_GT(r.saturated_updates, 0);
          EXPECT_GT(r.tilt_clamped_updates, 0);
        }
        std::printf("%-28s %-11s %-9s %-10s updates %6ld saturated %6ld tilt-clamped %6ld  max diff %.3g\n",
                    sc.name.c_str(), AntiWindupName(aw), FeedforwardName(ff), set_name, r.updates,
                    r.saturated_updates, r.tilt_clamped_updates, r.worst.diff);
        worst_overall = std::max(worst_overall, r.worst.diff);
      }
    }
  }
  std::printf("largest scaled difference over all runs: %.3g\n", worst_overall);
  RecordProperty("max_scaled_difference", std::to_string(worst_overall));
}

// The single terms, including the paths the runs above seldom take: |beta| below 1e-300, a huge
// mu beta^2 (exp's argument clamped), negative beta with alpha != 1.
TEST(ControllerC, NlpidTermMatches) {
  for (double beta : {0.0, -0.0, 1e-310, -3e-200, 0.02, -0.7, 1.0, 3.5, -40.0, 1e3}) {
    for (double alpha : {1.0, 0.5, 0.85, 1.5}) {
      for (double mu : {0.0, 1.0, 10.0, 1e6}) {
        const double a = NlpidTerm(beta, 2.0, 3.0, alpha, mu);
        const double b = nlpid_term(beta, 2.0, 3.0, alpha, mu);
        EXPECT_LE(ScaledDifference(a, b), kTolerance) << beta << " " << alpha << " " << mu;
      }
    }
  }
}

// NaN containment is the simulator's: a NaN position measurement drives the outer integrators
// to -integral_max and the tilt setpoints to -tilt_max (flagged as clamped) and the thrust to 0,
// in both implementations, and an attitude channel with finite inputs stays finite.
TEST(ControllerC, NanMeasurementIsContainedAsInTheSimulator) {
  const Params p = DocumentedParams();
  Scenario sc = PresetScenario("square");
  const nlpid_cascade_config ccfg = CConfig(sc);
  ControlSetpoint r{{1.0, 0.5, 0.2}, {0, 0, 0}, {0, 0, 0}, 0.1};
  std::array<double, 12> meas{};
  meas[0] = meas[2] = std::numeric_limits<double>::quiet_NaN();
  ControllerState st;
  nlpid_cascade_state cst;
  nlpid_cascade_reset(&cst);
  const ControllerCommand c = ControllerStep(p, sc.plant, sc.controller, sc.dt_s, r, meas, false, &st);
  const nlpid_setpoint sp = CSetpoint(r);
  nlpid_command cc;
  nlpid_cascade_step(p.data(), &ccfg, &sp, meas.data(), 0, &cst, &cc);
  EXPECT_EQ(st.integral[kChX], -sc.controller.integral_max[kChX]);
  EXPECT_EQ(cst.integral[kChX], st.integral[kChX]);
  EXPECT_EQ(cst.integral[kChZ], st.integral[kChZ]);
  EXPECT_EQ(cst.integral[kChY], st.integral[kChY]);
  EXPECT_EQ(cst.attitude_ref_rad[1], -sc.controller.tilt_max_rad);
  EXPECT_EQ(cst.attitude_ref_rad[1], st.attitude_ref[1]);
  EXPECT_EQ(cst.attitude_ref_rad[0], st.attitude_ref[0]);
  EXPECT_TRUE(st.tilt_clamped);
  EXPECT_NE(cst.tilt_clamped, 0);
  EXPECT_EQ(c.thrust_N, 0.0);
  EXPECT_EQ(cc.thrust_N, 0.0);
  EXPECT_TRUE(std::isfinite(cc.torque_Nm[2]));
  EXPECT_LE(ScaledDifference(c.torque_B[2], cc.torque_Nm[2]), kTolerance);
}

}  // namespace
}  // namespace quadsim
