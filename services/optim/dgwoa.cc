#include "optim/dgwoa.h"

#include <algorithm>
#include <cmath>

namespace optim {

double Dgwoa::ConvergenceFactor(int g) const {
  if (options_.dgwoa.schedule != DgwoaOptions::Schedule::kLog) return Gwo::ConvergenceFactor(g);
  // eq. 22, mu read as kappa: a = 2 (1 - ln(1 + kappa T / T_max)), clamped to [0, 2].
  const double a = 2.0 * (1.0 - std::log(1.0 + options_.dgwoa.kappa * Progress(g)));
  return std::clamp(a, 0.0, 2.0);
}

std::array<double, 3> Dgwoa::LeaderConvergenceFactors(int g) const {
  if (options_.dgwoa.schedule != DgwoaOptions::Schedule::kLogLeaderMu) return Gwo::LeaderConvergenceFactors(g);
  // eq. 22 with mu = mu_Omega (eq. 25), one factor per leader. mu_Omega lies in [0, 1), so a_Omega
  // ends between 2 (1 - ln 2) = 0.61 and 2: this reading never fully stops exploring.
  const double p = Progress(g);
  const std::array<double, 3> mu = LeaderMu();
  std::array<double, 3> a{};
  for (int l = 0; l < 3; ++l) a[l] = std::clamp(2.0 * (1.0 - std::log(1.0 + mu[l] * p)), 0.0, 2.0);
  return a;
}

std::array<double, 3> Dgwoa::DgwoaWeights() const {
  const std::array<double, 3> fallback = options_.dgwoa.fixed_weights;
  if (options_.dgwoa.weights == DgwoaOptions::Weights::kFixed || state_.leaders.size() < 3) return fallback;
  const std::array<double, 3> mu = LeaderMu();
  const double total = mu[0] + mu[1] + mu[2];
  if (!(total > 0)) return fallback;
  return {mu[0] / total, mu[1] / total, mu[2] / total};  // eq. 26
}

}  // namespace optim
