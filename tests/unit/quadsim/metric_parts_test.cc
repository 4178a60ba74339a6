// The kernel's metric parts, each fed by hand with steps whose metrics have a closed form: the
// very code SimulateLanes runs, without the plant or the controller.
#include "quadsim/metric_parts.h"

#include <gtest/gtest.h>

#include <cmath>

#include "quadsim/scenario.h"

namespace quadsim::impl {
namespace {

// A scalar lane held still at `pos` with error `e`, flying or not, at step k of dt = 0.01.
struct Feed {
  PreparedScenario ps;
  LaneState<double> x{};
  LaneMix<double> mix{};
  CascadeCommand<double> demand{};
  PreparedScenario::RefRow ref{};
  double e[3] = {0, 0, 0}, att_ref[3] = {0, 0, 0};
  double dt = 0.01;
  StepView<double> At(int k, bool alive = true) const {
    return StepView<double>{k, k * dt, dt, ref, x, e, demand, att_ref, mix, alive};
  }
};

TEST(MetricParts, TrackingIntegralsAreTheRectangleRuleOfTimesAbsoluteError) {
  Feed f;
  f.e[0] = 0.5;
  f.e[2] = -2;
  f.att_ref[1] = 0.1;  // theta = 0: an attitude error of 0.1 rad
  TrackingIntegrals<double> part(f.ps);
  const int n = 100;
  for (int k = 0; k < n; ++k) part.Accumulate(f.At(k));
  part.Accumulate(f.At(n, false));  // a step after the lane died adds nothing
  Metrics m;
  part.Finish(0, LaneEnd{n * f.dt, n}, m);
  // sum_k t_k dt |e| = |e| dt^2 n (n - 1) / 2
  const double sum_t_dt = f.dt * f.dt * n * (n - 1) / 2.0;
  EXPECT_NEAR(m.itae[0], 0.5 * sum_t_dt, 1e-12);
  EXPECT_EQ(m.itae[1], 0.0);
  EXPECT_NEAR(m.itae[2], 2 * sum_t_dt, 1e-12);
  EXPECT_NEAR(m.itae[4], 0.1 * sum_t_dt, 1e-12);
  EXPECT_NEAR(m.rms_error[2], 2.0, 1e-12);
  EXPECT_EQ(m.max_error[0], 0.5);
}

TEST(MetricParts, ControlEnergyIsZeroAtHoverAndGrowsWithTheDeviation) {
  Feed f;
  const PlantParams& pp = f.ps.scenario.plant;
  const double hover = std::sqrt(pp.mass_kg * pp.gravity / (4.0 * pp.thrust_coeff));
  ControlEnergy<double> at_hover(f.ps), above(f.ps);
  for (double& w : f.mix.w) w = hover;
  for (int k = 0; k < 50; ++k) at_hover.Accumulate(f.At(k));
  // Every rotor at sqrt(2) x hover speed: (2 - 1)^2 per rotor, 4 per step.
  for (double& w : f.mix.w) w = std::sqrt(2.0) * hover;
  for (int k = 0; k < 50; ++k) above.Accumulate(f.At(k));
  Metrics a, b;
  at_hover.Finish(0, LaneEnd{0.5, 50}, a);
  above.Finish(0, LaneEnd{0.5, 50}, b);
  EXPECT_NEAR(a.energy, 0.0, 1e-20);
  EXPECT_NEAR(b.energy, 4.0 * 50 * f.dt, 1e-9);
}

TEST(MetricParts, PeakTiltAndSaturatedStepsCountOnlyFlyingSteps) {
  Feed f;
  PeakTilt<double> tilt(f.ps);
  SaturatedSteps<double> saturated(f.ps);
  for (int k = 0; k < 10; ++k) {
    f.x.s[kPhi] = 0.01 * k;
    f.x.s[kTheta] = -0.02 * k;
    f.mix.saturated = k % 2 == 0;
    tilt.Accumulate(f.At(k));
    saturated.Accumulate(f.At(k));
  }
  f.x.s[kTheta] = 1.0;
  f.mix.saturated = true;
  tilt.Accumulate(f.At(10, false));
  saturated.Accumulate(f.At(10, false));
  Metrics m;
  tilt.Finish(0, LaneEnd{0.1, 10}, m);
  saturated.Finish(0, LaneEnd{0.1, 10}, m);
  EXPECT_DOUBLE_EQ(m.peak_tilt_rad, 0.18);
  EXPECT_DOUBLE_EQ(m.saturation_fraction, 0.5);
}

TEST(MetricParts, StepSegmentsMeasureOvershootAndSettlingOfARampedResponse) {
  Feed f;
  // One 1 m step of x over steps [0, 200): the response ramps to 1.25 at step 50, back down to the
  // target at step 120, and sits there.
  PreparedScenario::StepSegment sg;
  sg.axis = 0;
  sg.k0 = 0;
  sg.k1 = 200;
  sg.t0_s = 0;
  sg.t1_s = 2.0;
  sg.to = 1.0;
  sg.delta = 1.0;
  f.ps.segments[0].push_back(sg);
  StepSegments<double> part(f.ps);
  for (int k = 0; k < 200; ++k) {
    f.x.s[0] = k < 50 ? 1.25 * k / 50.0 : k < 120 ? 1.25 - 0.25 * (k - 50) / 70.0 : 1.0;
    part.Accumulate(f.At(k));
  }
  Metrics m;
  part.Finish(0, LaneEnd{2.0, 200}, m);
  EXPECT_NEAR(m.max_overshoot_pct, 25.0, 1e-9);
  // x stays above the 2 % band (1.02) while (k - 50) / 70 < 0.92, up to k = 114 (t = 1.14 s): it
  // settles one step later, at 1.15 s.
  EXPECT_NEAR(m.max_settling_s, 1.15, 1e-9);
}

}  // namespace
}  // namespace quadsim::impl
