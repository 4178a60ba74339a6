#include "tuning/objective.h"

#include <sstream>
#include <stdexcept>

namespace tuning {

const std::vector<FlightTerm>& FlightTerms() {
  // An overshoot is a percentage (excess / 100), a settling time a share of the horizon, a tilt in
  // radians and a saturated share of steps are used as they are.
  static const std::vector<FlightTerm> kTerms = {
      {"worst step overshoot", "%", "max_overshoot_pct", "overshoot_penalty_per_pct",
       &quadsim::Metrics::max_overshoot_pct, &ObjectiveSpec::max_overshoot_pct,
       &ObjectiveSpec::overshoot_penalty_per_pct, [](const quadsim::Scenario&) { return 100.0; }},
      {"worst step settling time", "s", "max_settling_s", "settling_penalty_per_s", &quadsim::Metrics::max_settling_s,
       &ObjectiveSpec::max_settling_s, &ObjectiveSpec::settling_penalty_per_s,
       [](const quadsim::Scenario& s) { return s.t_final_s; }},
      {"peak tilt", "rad", "max_tilt_rad", "tilt_penalty_per_rad", &quadsim::Metrics::peak_tilt_rad,
       &ObjectiveSpec::max_tilt_rad, &ObjectiveSpec::tilt_penalty_per_rad,
       [](const quadsim::Scenario&) { return 1.0; }},
      {"saturated share of steps", "", "max_saturation_fraction", "saturation_penalty",
       &quadsim::Metrics::saturation_fraction, &ObjectiveSpec::max_saturation_fraction,
       &ObjectiveSpec::saturation_penalty, [](const quadsim::Scenario&) { return 1.0; }},
  };
  return kTerms;
}

ObjectiveSpec ObjectiveSpec::Preset(const std::string& name) {
  ObjectiveSpec o;
  if (name == "engineering") return o;
  if (name == "paper-itae") {
    o.preset = name;
    o.max_overshoot_pct = INFINITY;
    o.require_stable_hover = false;
    o.stability_margin_per_s = 0;
    o.min_damping_ratio = -1;
    return o;
  }
  throw std::invalid_argument("objective.preset '" + name + "' is unknown; expected engineering or paper-itae");
}

bool ObjectiveSpec::HasLimits() const {
  for (const FlightTerm& t : FlightTerms()) {
    if (std::isfinite(this->*t.limit)) return true;
  }
  return require_stable_hover || HasMarginLimits();
}

void ObjectiveSpec::Validate() const {
  auto positive = [](const char* field, double v) {
    if (std::isnan(v) || v < 0) {
      std::ostringstream os;
      os << "objective." << field << " must be >= 0, got " << v;
      throw std::invalid_argument(os.str());
    }
  };
  for (const FlightTerm& t : FlightTerms()) {
    positive(t.limit_field, this->*t.limit);
    positive(t.penalty_field, this->*t.penalty);
  }
  positive("stability_margin_per_s", stability_margin_per_s);
  for (const auto& [field, v] : {std::pair{"min_gain_margin_db", min_gain_margin_db},
                                 {"min_phase_margin_deg", min_phase_margin_deg},
                                 {"min_delay_margin_ms", min_delay_margin_ms},
                                 {"min_disk_margin", min_disk_margin}}) {
    if (!(v >= 0) || !std::isfinite(v)) {
      std::ostringstream os;
      os << "objective." << field << " must be a finite number >= 0 (0: no limit), got " << v;
      throw std::invalid_argument(os.str());
    }
  }
  if (!(max_sensitivity_peak >= 1)) {
    std::ostringstream os;
    os << "objective.max_sensitivity_peak must be >= 1 (inf: no limit), got " << max_sensitivity_peak;
    throw std::invalid_argument(os.str());
  }
  if (!(min_damping_ratio >= -1 && min_damping_ratio <= 1)) {
    std::ostringstream os;
    os << "objective.min_damping_ratio must lie in [-1, 1], got " << min_damping_ratio;
    throw std::invalid_argument(os.str());
  }
}

}  // namespace tuning
