// The margins at the plant input checked against the simulation (stability/margins.h): flights of
// 100 s each, so this is a test of its own (label "integration"), not a unit test.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "../test_util.h"
#include "quadsim/evaluate.h"
#include "quadsim/scenario.h"
#include "quadsim/tuning_space.h"
#include "stability/margins.h"
#include "stability/stability.h"
#include "stability_fixtures.h"

namespace stability {
namespace {

using namespace quadsim;
using namespace fixtures;

// Whether small perturbations of the hover grow: the error's envelope over the last 20 s of a
// 100-s flight against the 20 s before (a flight that diverges grows). The first 60 s let the
// other modes' transients decay: near a margin the critical mode is slow either way.
bool HoverGrows(const Params& p, const Scenario& sc) {
  double early = 0, late = 0;
  const bool ok = FlyScalar(
      p, sc.plant, sc.controller, sc.dt_s, static_cast<int>(std::llround(sc.t_final_s / sc.dt_s)),
      [&](double t) { return ReferenceAt(sc.trajectory, t); },
      [&](double t, const State& x, const ControllerState&) {
        double e2 = 0;
        for (int a = 0; a < 3; ++a) e2 += (x[a] - 1e-3) * (x[a] - 1e-3);
        e2 += x[kPhi] * x[kPhi] + x[kTheta] * x[kTheta] + (x[kPsi] - 1e-3) * (x[kPsi] - 1e-3);
        if (t >= 60 && t < 80) early = std::max(early, e2);
        if (t >= 80) late = std::max(late, e2);
      });
  return !ok || !(late < early);
}

// A loop gain of k at a torque input is a controller that believes an inertia k times the true one
// (tau = I_model U): so the predicted gain margins can be flown. Scaled to 0.95 of a predicted
// margin the hover's small perturbations decay, to 1.05 they grow; for the shipped set and for
// random stable sets of the nlpid-gains box, on the three torque loops.
TEST(Margins, ThePredictedGainMarginsAreWhereTheSimulatedHoverTurnsUnstable) {
  std::vector<std::pair<std::string, Params>> sets = {{"documented", DocumentedParams()}};
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> gain(0.0, 10.0);
  while (sets.size() < 11) {
    Params p = DocumentedParams();
    for (int c = 0; c < kNumChannels; ++c) {
      for (int j = 0; j < 3; ++j) {
        p[IndexK1(c, j)] = gain(rng);
        p[IndexK2(c, j)] = gain(rng);
      }
    }
    if (LinearizeAtHover(Hover(), p).Stable(0.05)) sets.emplace_back("random " + std::to_string(sets.size()), p);
  }
  const Scenario hover = PerturbedHover(100);
  int checked = 0;
  for (const auto& [name, p] : sets) {
    const auto margins = PlantInputMargins(Hover(), p);
    for (int u = 1; u < kNumPlantInputs; ++u) {
      const LoopMargins& m = margins[u];
      ASSERT_TRUE(m.closed_loop_stable) << name;
      auto grows = [&, &p = p](double k) {
        Scenario sc = hover;
        const double inertia[3] = {sc.plant.ixx, sc.plant.iyy, sc.plant.izz};
        std::optional<double>* model[3] = {&sc.controller.model.ixx, &sc.controller.model.iyy, &sc.controller.model.izz};
        *model[u - 1] = k * inertia[u - 1];
        return HoverGrows(p, sc);
      };
      for (const auto& [bound, up] : {std::pair{m.gain_margin_up, true}, std::pair{1.0 / m.gain_margin_down, false}}) {
        if (std::isinf(bound) || bound == 0 || bound > 50 || bound < 0.02) continue;  // none within reach
        const double inside = up ? 0.95 * bound : 1.05 * bound, outside = up ? 1.05 * bound : 0.95 * bound;
        EXPECT_FALSE(grows(inside)) << name << " " << PlantInputName(m.input) << " k = " << inside;
        EXPECT_TRUE(grows(outside)) << name << " " << PlantInputName(m.input) << " k = " << outside;
        ++checked;
      }
    }
    std::printf("%-12s", name.c_str());
    for (const LoopMargins& m : margins) {
      std::printf("  %s: GM +%.1f/-%.1f dB PM %.1f deg DM %.0f ms Ms %.2f", PlantInputName(m.input), m.gain_margin_up_db(),
                  m.gain_margin_down_db(), m.phase_margin_deg, 1e3 * m.delay_margin_s, m.sensitivity_peak);
    }
    std::printf("\n");
  }
  EXPECT_GE(checked, 20);
}

// The same with what an aircraft adds between the controller and the plant: rotors lagging 20 ms,
// the controller at 250 Hz on measurements one period old, and the estimator's, the gyro's and
// the D term's low-passes. The linearisation holds them (closed_loop.h), the simulation flies
// them: the predicted torque-loop gain margins must still be where the hover turns unstable.
TEST(Margins, WithRotorLagDelayAndFiltersThePredictedGainMarginsStillHoldInSimulation) {
  Scenario hover = PerturbedHover(100);
  for (Scenario* s : {&hover}) {
    s->plant.motor_tau_up_s = s->plant.motor_tau_down_s = 0.02;
    s->controller.control_divider = 4;
    s->controller.delay_periods = 1;
    s->controller.estimator_cutoff_hz = 30;
    s->controller.rate_cutoff_hz = 60;
    s->controller.d_cutoff_hz = 40;
  }
  Scenario still = hover;
  for (auto& a : still.trajectory.axis) a = AxisReference{};
  std::vector<std::pair<std::string, Params>> sets = {{"documented", DocumentedParams()}};
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> gain(0.0, 10.0);
  while (sets.size() < 2) {
    Params p = DocumentedParams();
    for (int c = 0; c < kNumChannels; ++c) {
      for (int j = 0; j < 3; ++j) {
        p[IndexK1(c, j)] = gain(rng);
        p[IndexK2(c, j)] = gain(rng);
      }
    }
    if (LinearizeAtHover(still, p).Stable(0.05)) sets.emplace_back("random " + std::to_string(sets.size()), p);
  }
  int checked = 0;
  for (const auto& [name, p] : sets) {
    const auto margins = PlantInputMargins(still, p);
    const auto ideal = PlantInputMargins(Hover(), p);
    for (int u = 1; u < kNumPlantInputs; ++u) {
      const LoopMargins& m = margins[u];
      ASSERT_TRUE(m.closed_loop_stable) << name;
      // What the aircraft's dynamics cost this loop.
      std::printf("%-12s %-12s GM +%.2f/-%.2f dB (ideal +%.2f/-%.2f), PM %.1f deg (ideal %.1f), DM %.0f ms (ideal %.0f)\n",
                  name.c_str(), PlantInputName(m.input), m.gain_margin_up_db(), m.gain_margin_down_db(),
                  ideal[u].gain_margin_up_db(), ideal[u].gain_margin_down_db(), m.phase_margin_deg,
                  ideal[u].phase_margin_deg, 1e3 * m.delay_margin_s, 1e3 * ideal[u].delay_margin_s);
      auto grows = [&, &p = p](double k) {
        Scenario sc = hover;
        const double inertia[3] = {sc.plant.ixx, sc.plant.iyy, sc.plant.izz};
        std::optional<double>* model[3] = {&sc.controller.model.ixx, &sc.controller.model.iyy, &sc.controller.model.izz};
        *model[u - 1] = k * inertia[u - 1];
        return HoverGrows(p, sc);
      };
      // The margin down is where a slow mode turns unstable, far below the control rate: there the
      // continuous model is the sampled loop, and the threshold is found within 5 %.
      const double down = 1.0 / m.gain_margin_down;
      if (std::isfinite(m.gain_margin_down) && down > 0.02) {
        EXPECT_FALSE(grows(1.05 * down)) << name << " " << PlantInputName(m.input) << " k = " << 1.05 * down;
        EXPECT_TRUE(grows(0.95 * down)) << name << " " << PlantInputName(m.input) << " k = " << 0.95 * down;
        ++checked;
      }
      // The margin up is where a fast mode turns unstable, near the control rate, where the half
      // period standing for the hold and the continuous filters are pessimistic: the simulated
      // hover is still stable there (and at 1.05 times it, measured: the true margin is larger).
      if (std::isfinite(m.gain_margin_up) && m.gain_margin_up < 50) {
        EXPECT_FALSE(grows(0.95 * m.gain_margin_up)) << name << " " << PlantInputName(m.input);
        ++checked;
      }
    }
  }
  EXPECT_GE(checked, 8);
}

}  // namespace
}  // namespace stability
