#include "report/stability_report.h"

#include <cmath>
#include <cstdio>
#include <sstream>

#include "report/report.h"

namespace report {
namespace {

void WriteLinear(common::JsonWriter& w, const stability::LinearAnalysis& l) {
  w.BeginObject();
  if (l.t_s >= 0) w.Field("t_s", l.t_s);
  w.Field("num_states", l.num_states);
  w.Field("spectral_abscissa_per_s", l.spectral_abscissa);
  w.Field("min_damping_ratio", l.min_damping_ratio);
  w.Field("least_damped_frequency_rad_s", l.least_damped_frequency_rad_s);
  w.Field("stable", l.Stable());
  w.Key("eigenvalues").BeginArray();
  for (const auto& e : l.eigenvalues) {
    const double re_im[2] = {e.real(), e.imag()};
    w.Array(re_im, re_im + 2);
  }
  w.EndArray();
  w.EndObject();
}

}  // namespace

void WriteFlownJson(common::JsonWriter& w, const quadsim::Scenario& sc) {
  const quadsim::PlantParams& p = sc.plant;
  const quadsim::ControllerOptions& co = sc.controller;
  const double period = sc.dt_s * co.control_divider;
  w.BeginObject();
  w.Key("plant").BeginObject();
  w.Field("airframe", p.airframe);
  w.Field("frame", p.rotors.empty() ? std::string(quadsim::FrameName(p.frame)) : "custom");
  w.Field("rotors", p.NumRotors());
  w.Field("mass_kg", p.mass_kg);
  w.ArrayField("inertia_kg_m2", std::vector<double>{p.ixx, p.iyy, p.izz});
  w.ArrayField("drag_kg_s", std::vector<double>{p.drag_x, p.drag_y, p.drag_z});
  w.Field("arm_m", p.arm_m);
  w.Field("thrust_coeff", p.thrust_coeff);
  w.Field("drag_coeff", p.drag_coeff);
  w.Field("rotor_speed_min_rad_s", p.rotor_speed_min);
  w.Field("rotor_speed_max_rad_s", p.rotor_speed_max);
  w.Field("motor_tau_up_s", p.motor_tau_up_s);
  w.Field("motor_tau_down_s", p.motor_tau_down_s);
  w.Field("hover_thrust_fraction", p.mass_kg * p.gravity / p.MaxThrust());
  w.EndObject();
  w.Key("firmware").BeginObject();
  w.Field("control_rate_hz", 1.0 / period);
  w.Field("delay_periods", co.delay_periods);
  w.Field("delay_ms", 1e3 * period * co.delay_periods);
  // A cut-off of 0 is no filter, written as null.
  auto cutoff = [&](const char* key, double hz) { w.Field(key, hz > 0 ? hz : NAN); };
  cutoff("estimator_cutoff_hz", co.estimator_cutoff_hz);
  cutoff("rate_cutoff_hz", co.rate_cutoff_hz);
  cutoff("d_cutoff_hz", co.d_cutoff_hz);
  w.EndObject();
  const quadsim::BelievedModel m = quadsim::BelievedModelOf(p, co);
  w.Key("controller_believes").BeginObject();
  w.Field("mass_kg", m.mass_kg);
  w.ArrayField("inertia_kg_m2", std::vector<double>(m.inertia.begin(), m.inertia.end()));
  w.ArrayField("drag_kg_s", std::vector<double>(m.drag.begin(), m.drag.end()));
  w.Field("is_the_plant", co.model.Empty());
  w.EndObject();
  w.EndObject();
}

std::string FlownText(const quadsim::Scenario& sc) {
  const quadsim::PlantParams& p = sc.plant;
  const quadsim::ControllerOptions& co = sc.controller;
  const double period = sc.dt_s * co.control_divider;
  char buf[600];
  std::string filters;
  const std::pair<const char*, double> f[] = {
      {"estimator", co.estimator_cutoff_hz}, {"gyro", co.rate_cutoff_hz}, {"D-term", co.d_cutoff_hz}};
  for (const auto& [name, hz] : f) {
    if (hz > 0) filters += (filters.empty() ? "" : ", ") + std::string(name) + " " + std::to_string(static_cast<int>(std::lround(hz))) + " Hz";
  }
  const quadsim::BelievedModel m = quadsim::BelievedModelOf(p, co);
  char lag_buf[64];
  std::snprintf(lag_buf, sizeof lag_buf, "%.3g / %.3g ms", 1e3 * p.motor_tau_up_s, 1e3 * p.motor_tau_down_s);
  const std::string lag = p.MotorLag() ? lag_buf : "none";
  std::snprintf(buf, sizeof buf,
                "flown: airframe %s, frame %s, %d rotors, %.4g kg, hover at %.1f %% of the maximum thrust, rotor lag %s; "
                "control at %.4g Hz, measurement delay %d periods (%.3g ms), filters %s; the controller believes %.4g kg "
                "and inertias %.4g, %.4g, %.4g kg m^2%s\n",
                p.airframe.c_str(), p.rotors.empty() ? quadsim::FrameName(p.frame) : "custom", p.NumRotors(), p.mass_kg,
                100.0 * p.mass_kg * p.gravity / p.MaxThrust(),
                lag.c_str(),
                1.0 / period, co.delay_periods, 1e3 * period * co.delay_periods, filters.empty() ? "none" : filters.c_str(),
                m.mass_kg, m.inertia[0], m.inertia[1], m.inertia[2], co.model.Empty() ? " (the plant's)" : "");
  return buf;
}

std::string StabilityVerdict(const stability::StabilityReport& r) {
  char buf[256];
  const auto& h = r.hover;
  std::snprintf(buf, sizeof buf,
                "%s at hover (linearisation, %d states: spectral abscissa %.4g 1/s, least-damped mode "
                "zeta = %.3f at %.3g rad/s)%s",
                h.Stable() ? "closed-loop stable" : "closed-loop UNSTABLE", h.num_states, h.spectral_abscissa,
                h.min_damping_ratio, h.least_damped_frequency_rad_s,
                r.exact ? "" : "; alpha != 1: secant estimate, the linearisation does not exist");
  std::string out = buf;
  if (!r.dynamics.empty()) {
    out += "; the linearisation holds ";
    for (size_t i = 0; i < r.dynamics.size(); ++i) out += (i ? ", " : "") + r.dynamics[i];
  }
  return out;
}

void WriteStabilityJson(common::JsonWriter& w, const stability::StabilityReport& r) {
  w.BeginObject();
  w.Field("verdict", StabilityVerdict(r));
  w.Field("exact", r.exact);
  w.Key("dynamics_in_linearisation").BeginArray();
  for (const std::string& u : r.dynamics) w.Value(u);
  w.EndArray();
  w.Key("hover");
  WriteLinear(w, r.hover);
  w.Field("worst_spectral_abscissa_per_s", r.worst_spectral_abscissa);
  w.Field("worst_min_damping_ratio", r.worst_min_damping_ratio);
  w.Key("along_reference").BeginArray();
  for (const auto& l : r.along_reference) WriteLinear(w, l);
  w.EndArray();
  w.Key("channel_polynomials").BeginArray();
  for (const auto& c : r.channels) {
    w.BeginObject();
    w.Field("channels", c.name);
    w.ArrayField("coefficients", c.coefficients);
    w.Field("routh_rhp_roots", c.rhp_roots);
    w.Field("hurwitz", c.hurwitz);
    w.Field("spectral_abscissa_per_s", c.spectral_abscissa);
    w.EndObject();
  }
  w.EndArray();
  // Theorem 1 treats each channel alone, with a perfect attitude loop under x and y and frozen
  // gains: it is not a statement about the closed loop, and the key says so.
  w.Key("theorem1_sector_condition_per_channel").BeginObject();
  for (int c = 0; c < quadsim::kNumChannels; ++c) {
    const auto& cc = r.sector[c];
    w.Key(quadsim::ChannelName(c)).BeginObject();
    w.Field("verdict", quadsim::CertificateName(cc.verdict));
    w.ArrayField("kp", std::vector<double>{cc.kp_min, cc.kp_max});
    w.ArrayField("kd", std::vector<double>{cc.kd_min, cc.kd_max});
    w.ArrayField("ki", std::vector<double>{cc.ki_min, cc.ki_max});
    w.EndObject();
  }
  w.EndObject();
  if (r.margins) {
    // An infinite margin (none within a factor of 1e6) is written as null.
    w.Key("margins_at_plant_input").BeginArray();
    for (const stability::LoopMargins& m : *r.margins) {
      w.BeginObject();
      w.Field("loop", stability::PlantInputName(m.input));
      w.Field("closed_loop_stable", m.closed_loop_stable);
      w.Field("gain_margin_up_db", m.gain_margin_up_db());
      w.Field("gain_margin_down_db", m.gain_margin_down_db());
      w.Field("phase_margin_deg", m.phase_margin_deg);
      w.Field("crossover_rad_s", m.crossover_rad_s);
      w.Field("delay_margin_ms", 1e3 * m.delay_margin_s);
      w.Field("sensitivity_peak", m.sensitivity_peak);
      w.Field("disk_margin", m.disk_margin);
      w.Field("disk_gain_low", m.disk_gain_low);
      w.Field("disk_gain_high", m.disk_gain_high);
      w.Field("disk_phase_deg", m.disk_phase_deg);
      w.EndObject();
    }
    w.EndArray();
  }
  w.EndObject();
}

std::string MarginsTable(const std::array<stability::LoopMargins, stability::kNumPlantInputs>& margins) {
  std::ostringstream os;
  char buf[320];
  auto db = [](double v) {
    char b[32];
    if (std::isinf(v)) return std::string(v > 0 ? "inf" : "-inf");
    std::snprintf(b, sizeof b, "%.1f", v);
    return std::string(b);
  };
  os << "margins at the plant input, loop broken one at a time at hover (docs/model.md, \"Margins\"):\n"
        "loop            GM up [dB]  GM down [dB]  PM [deg]  at [rad/s]  delay [ms]    Ms   disk alpha (gain, phase)\n";
  for (const stability::LoopMargins& m : margins) {
    std::snprintf(buf, sizeof buf, "%-14s %11s %13s %9s %11.3g %11s %5.2f   %.3f (x%.2f..x%s, +-%.1f deg)%s\n",
                  stability::PlantInputName(m.input), db(m.gain_margin_up_db()).c_str(),
                  db(-m.gain_margin_down_db()).c_str(), db(m.phase_margin_deg).c_str(), m.crossover_rad_s,
                  db(1e3 * m.delay_margin_s).c_str(), m.sensitivity_peak, m.disk_margin, m.disk_gain_low,
                  db(m.disk_gain_high).c_str(), m.disk_phase_deg, m.closed_loop_stable ? "" : "  UNSTABLE");
    os << buf;
  }
  return os.str();
}

std::string StabilityTable(const stability::StabilityReport& r) {
  std::ostringstream os;
  char buf[256];
  os << StabilityVerdict(r) << "\n";
  if (!r.along_reference.empty()) {
    std::snprintf(buf, sizeof buf,
                  "along the reference (%zu frozen points): worst spectral abscissa %.4g 1/s, worst zeta %.3f\n",
                  r.along_reference.size(), r.worst_spectral_abscissa, r.worst_min_damping_ratio);
    os << buf;
  }
  os << "\ncoupled channels at hover  Routh-Hurwitz  RHP roots  spectral abscissa [1/s]\n";
  for (const auto& c : r.channels) {
    std::snprintf(buf, sizeof buf, "%-26s %-14s %9d  %10.4g\n", c.name.c_str(), c.hurwitz ? "Hurwitz" : "NOT Hurwitz",
                  c.rhp_roots, c.spectral_abscissa);
    os << buf;
  }
  os << "\nTheorem 1 sector condition, per channel alone (decoupled, frozen gains; not a closed-loop "
        "statement):\nchannel  verdict           Kp sector          Kd sector          Ki sector\n";
  for (int c = 0; c < quadsim::kNumChannels; ++c) {
    const auto& cc = r.sector[c];
    std::snprintf(buf, sizeof buf, "%-8s %-16s [%6.3f, %6.3f]   [%6.3f, %6.3f]   [%6.3f, %6.3f]\n",
                  quadsim::ChannelName(c), quadsim::CertificateName(cc.verdict), cc.kp_min, cc.kp_max, cc.kd_min,
                  cc.kd_max, cc.ki_min, cc.ki_max);
    os << buf;
  }
  if (r.margins) os << "\n" << MarginsTable(*r.margins);
  return os.str();
}

std::string FlightJson(const quadsim::Scenario& scenario, const quadsim::DetailedResult& r,
                       const stability::StabilityReport& stability) {
  common::JsonWriter w;
  w.BeginObject();
  w.Field("scenario", scenario.name);
  w.Field("t_final_s", scenario.t_final_s);
  w.Field("dt_s", scenario.dt_s);
  w.Key("flown");
  WriteFlownJson(w, scenario);
  w.Key("result");
  WriteDetailedJson(w, r);
  w.Key("stability");
  WriteStabilityJson(w, stability);
  w.EndObject();
  return w.str();
}

}  // namespace report
