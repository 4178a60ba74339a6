// Parameter sets and scenarios that the stability tests share.
#pragma once

#include <array>

#include "../test_util.h"
#include "quadsim/evaluate.h"
#include "quadsim/scenario.h"
#include "quadsim/tuning_space.h"

namespace stability {
namespace fixtures {

using namespace quadsim;

// A linear PID per channel (P, D, I as K_j1; K_j2 = 0, alpha = mu = 1).
inline Params Linear(std::array<std::array<double, 3>, 6> pdi) {
  Params p{};
  for (int c = 0; c < kNumChannels; ++c) {
    for (int j = 0; j < 3; ++j) {
      p[IndexK1(c, j)] = pdi[c][j];
      p[IndexAlpha(c, j)] = 1.0;
      p[IndexMu(c, j)] = 1.0;
    }
  }
  return p;
}

// The example of an unstable loop that Theorem 1 certifies channel by channel: x 10, 10, 1 and
// theta 10, 6, 1 (P, D, I; K_j2 = 0), other channels moderate.
inline Params CertifiedButUnstable() {
  return Linear({{{10, 10, 1}, {2, 3, 0.5}, {4, 4, 1}, {20, 8, 2}, {10, 6, 1}, {4, 3, 0.5}}});
}

// A well-damped linear PID.
inline Params TamePid() { return Linear({{{1, 1.5, 0.05}, {1, 1.5, 0.05}, {4, 4, 1}, {40, 10, 2}, {40, 10, 2}, {4, 3, 0.5}}}); }

inline Params DocumentedParams() {
  return TuningSpace::Preset("nlpid-gains").Expand(
      testutil::ReadParameterFile(TUNER_SOURCE_DIR "/deploy/params/helical-nlpid-gains.txt"));
}

inline Scenario Hover() {
  Scenario sc = PresetScenario("helical");
  for (auto& a : sc.trajectory.axis) a = AxisReference{};
  return sc;
}

// A hover of t_final_s perturbed by 1 mm steps on x, y, z and a 1 mrad yaw step at t = 0.
inline Scenario PerturbedHover(double t_final_s) {
  Scenario sc = Hover();
  sc.t_final_s = t_final_s;
  for (int a = 0; a < 4; ++a) {
    TrajectoryTerm step;
    step.kind = TrajectoryTerm::Kind::kStep;
    step.amplitude = 1e-3;
    sc.trajectory.axis[a].terms = {step};
  }
  return sc;
}

}  // namespace fixtures
}  // namespace stability
