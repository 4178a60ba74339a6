#include "tuning/uncertainty.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <random>
#include <sstream>
#include <stdexcept>

namespace tuning {
namespace {

// A uniform double on [-1, 1) from the top 53 bits: portable, unlike std::uniform_real_distribution.
double UniformPm1(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * (2.0 / 9007199254740992.0) - 1.0; }

void Fail(const std::string& field, const char* what, double v) {
  std::ostringstream os;
  os << field << " " << what << ", got " << v;
  throw std::invalid_argument(os.str());
}

}  // namespace

const char* DrawAggregateName(DrawAggregate a) {
  switch (a) {
    case DrawAggregate::kWorst: return "worst";
    case DrawAggregate::kMean: return "mean";
    case DrawAggregate::kCvar: return "cvar";
  }
  return "?";
}

DrawAggregate ParseDrawAggregate(const std::string& name) {
  if (name.empty() || name == "worst") return DrawAggregate::kWorst;
  if (name == "mean") return DrawAggregate::kMean;
  if (name == "cvar") return DrawAggregate::kCvar;
  throw std::invalid_argument("uncertainty.aggregate must be 'worst', 'mean' or 'cvar', got '" + name + "'");
}

void Uncertainty::Validate(const std::string& field) const {
  const std::pair<const char*, double> pcts[] = {{".mass_pct", mass_pct},
                                                 {".inertia_pct", inertia_pct},
                                                 {".thrust_coeff_pct", thrust_coeff_pct},
                                                 {".motor_tau_pct", motor_tau_pct}};
  for (const auto& [name, v] : pcts) {
    if (!(v >= 0 && v < 100)) Fail(field + name, "must lie in [0, 100) %", v);
  }
  if (samples < 1 || samples > 1000) Fail(field + ".samples", "must lie in [1, 1000]", samples);
  if (delay_periods < 0 || delay_periods > quadsim::kMaxDelayPeriods) {
    Fail(field + ".delay_periods", "must lie in [0, 50]", delay_periods);
  }
  if (!(cvar_alpha > 0 && cvar_alpha <= 1)) Fail(field + ".cvar_alpha", "must lie in (0, 1]", cvar_alpha);
}

std::vector<quadsim::Scenario> DrawScenarios(const quadsim::Scenario& nominal, const Uncertainty& u) {
  std::vector<quadsim::Scenario> out;
  std::mt19937_64 rng(u.seed);
  // The controller believes the nominal vehicle: its model is pinned to the nominal values, so a
  // drawn plant cannot leak into the thrust law, the torques or the drag feed-forward.
  const quadsim::BelievedModel believed = quadsim::BelievedModelOf(nominal.plant, nominal.controller);
  for (int k = 0; k < u.samples; ++k) {
    quadsim::Scenario s = nominal;
    s.name = nominal.name + " draw " + std::to_string(k + 1) + "/" + std::to_string(u.samples);
    quadsim::ControllerModel& m = s.controller.model;
    m.mass_kg = believed.mass_kg;
    m.ixx = believed.inertia[0];
    m.iyy = believed.inertia[1];
    m.izz = believed.inertia[2];
    m.drag_x = believed.drag[0];
    m.drag_y = believed.drag[1];
    m.drag_z = believed.drag[2];
    // The mixer's b only when b is drawn: otherwise it is the plant's anyway, and the job keeps the
    // fingerprint it had.
    if (u.thrust_coeff_pct > 0) m.thrust_coeff = believed.thrust_coeff;
    // Every draw takes the same numbers from the generator, whichever tolerances are zero, so
    // that turning one tolerance on leaves the others' draws where they were.
    const double um = UniformPm1(rng), ux = UniformPm1(rng), uy = UniformPm1(rng), uz = UniformPm1(rng);
    const double ub = UniformPm1(rng), ut = UniformPm1(rng);
    const std::uint64_t ud = rng();
    quadsim::PlantParams& p = s.plant;
    p.mass_kg *= 1.0 + um * u.mass_pct / 100.0;
    p.ixx *= 1.0 + ux * u.inertia_pct / 100.0;
    p.iyy *= 1.0 + uy * u.inertia_pct / 100.0;
    p.izz *= 1.0 + uz * u.inertia_pct / 100.0;
    const double b = 1.0 + ub * u.thrust_coeff_pct / 100.0;
    p.thrust_coeff *= b;
    for (quadsim::Rotor& r : p.rotors) r.thrust_coeff *= b;
    const double t = 1.0 + ut * u.motor_tau_pct / 100.0;
    p.motor_tau_up_s *= t;
    p.motor_tau_down_s *= t;
    s.controller.delay_periods += static_cast<int>(ud % static_cast<std::uint64_t>(u.delay_periods + 1));
    out.push_back(std::move(s));
  }
  return out;
}

double AggregateDraws(const DrawGroup& g, const std::vector<double>& f) {
  switch (g.aggregate) {
    case DrawAggregate::kWorst: return *std::max_element(f.begin(), f.end());
    case DrawAggregate::kMean: {
      double sum = 0;
      for (double v : f) sum += v;
      return sum / static_cast<double>(f.size());
    }
    case DrawAggregate::kCvar: {
      std::vector<double> sorted = f;
      std::sort(sorted.begin(), sorted.end(), std::greater<double>());
      const size_t k = std::max<size_t>(1, static_cast<size_t>(std::ceil(g.cvar_alpha * static_cast<double>(f.size()) - 1e-9)));
      double sum = 0;
      for (size_t i = 0; i < k; ++i) sum += sorted[i];
      return sum / static_cast<double>(k);
    }
  }
  return NAN;
}

}  // namespace tuning
