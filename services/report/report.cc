#include "report/report.h"

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace report {
namespace {

const char* kAxis[3] = {"x", "y", "z"};
const char* kItae[6] = {"x", "y", "z", "phi", "theta", "psi"};

std::string Fmt(const char* fmt, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, fmt, v);
  return buf;
}

}  // namespace

void WriteDetailedJson(common::JsonWriter& w, const quadsim::DetailedResult& r) {
  const quadsim::Metrics& m = r.metrics;
  w.BeginObject();
  w.Field("status", quadsim::SimStatusName(m.status));
  w.Field("divergence_cause", quadsim::DivergenceCauseName(m.cause));
  w.Field("t_end_s", m.t_end_s);
  w.Field("f", m.f);
  w.Field("fitness", m.fitness);
  w.Field("opi", m.opi);
  w.Key("itae").BeginObject();
  for (int i = 0; i < 6; ++i) w.Field(kItae[i], m.itae[i]);
  w.EndObject();
  w.Field("energy", m.energy);
  w.Key("rms_error_m").BeginObject();
  for (int i = 0; i < 3; ++i) w.Field(kAxis[i], m.rms_error[i]);
  w.EndObject();
  w.Key("max_error_m").BeginObject();
  for (int i = 0; i < 3; ++i) w.Field(kAxis[i], m.max_error[i]);
  w.EndObject();
  w.Field("saturation_fraction", m.saturation_fraction);
  w.Field("max_overshoot_pct", m.max_overshoot_pct);
  w.Field("max_settling_s", m.max_settling_s);
  w.Field("peak_tilt_rad", m.peak_tilt_rad);
  w.Key("step_segments").BeginArray();
  for (const auto& s : r.steps) {
    w.BeginObject();
    w.Field("axis", kAxis[s.axis]);
    w.Field("t_start_s", s.t_start_s);
    w.Field("t_end_s", s.t_end_s);
    w.Field("from", s.from);
    w.Field("to", s.to);
    w.Field("rise_time_s", s.rise_time_s);
    w.Field("settling_time_s", s.settling_time_s);
    w.Field("overshoot_pct", s.overshoot_pct);
    w.Field("max", s.max);
    w.Field("min", s.min);
    w.EndObject();
  }
  w.EndArray();
  w.EndObject();
}

std::string DetailedTable(const quadsim::DetailedResult& r) {
  const quadsim::Metrics& m = r.metrics;
  std::ostringstream os;
  os << "status        " << quadsim::SimStatusName(m.status);
  if (m.status != quadsim::SimStatus::kOk) {
    os << " at t = " << m.t_end_s << " s (" << quadsim::DivergenceCauseName(m.cause) << ")";
  }
  os << "\nobjective f   " << Fmt("%.6g", m.f) << "   (fitness 1/(1+f) = " << Fmt("%.6g", m.fitness)
     << ")\nenergy E      " << Fmt("%.6g", m.energy) << "\nsaturation    "
     << Fmt("%.2f", 100 * m.saturation_fraction) << " % of steps\npeak tilt     "
     << Fmt("%.1f", m.peak_tilt_rad * 57.29577951308232) << " deg\nworst step    overshoot "
     << Fmt("%.1f", m.max_overshoot_pct) << " %, settling " << Fmt("%.2f", m.max_settling_s) << " s\n\n";
  os << "axis      ITAE       RMS err [m]  max err [m]\n";
  for (int a = 0; a < 3; ++a) {
    os << kAxis[a] << "    " << Fmt("%10.5g", m.itae[a]) << "   "
       << Fmt("%10.5g", m.rms_error[a]) << "   " << Fmt("%10.5g", m.max_error[a]) << "\n";
  }
  if (!r.steps.empty()) {
    os << "\nstep segments (Table 3): axis  t0 [s]  from -> to   rise [s]  settle [s]  overshoot   max      min\n";
    for (const auto& s : r.steps) {
      char buf[200];
      std::snprintf(buf, sizeof buf, "                         %-4s %6.1f  %5.2f -> %5.2f  %8.3f  %9.3f  %8.2f %%  %7.4f  %7.4f\n",
                    kAxis[s.axis], s.t_start_s, s.from, s.to, s.rise_time_s, s.settling_time_s,
                    s.overshoot_pct, s.max, s.min);
      os << buf;
    }
    os << "(-1: not reached within the segment)\n";
  }
  return os.str();
}

void WriteTraceCsv(const std::string& path, const std::vector<quadsim::TraceRow>& trace, int every, int rotors) {
  std::ofstream out(path);
  if (!out) throw std::invalid_argument("cannot write trace file '" + path + "'");
  out << "t,x_ref,y_ref,z_ref,yaw_ref,x,y,z,vx,vy,vz,phi,theta,psi,p,q,r,ft,tau_x,tau_y,tau_z";
  for (int i = 0; i < rotors; ++i) out << ",omega" << i + 1;
  out << "\n";
  char buf[64];
  for (size_t k = 0; k < trace.size(); k += static_cast<size_t>(every)) {
    const auto& row = trace[k];
    std::string line;
    auto put = [&](double v) {
      std::snprintf(buf, sizeof buf, "%.9g", v);
      if (!line.empty()) line += ',';
      line += buf;
    };
    put(row.t);
    for (double v : row.ref) put(v);
    for (double v : row.state) put(v);
    for (double v : row.cmd) put(v);
    for (int i = 0; i < rotors; ++i) put(row.rotor[i]);
    out << line << '\n';
  }
}

std::vector<double> ParseNumberList(const std::string& text, const std::string& origin) {
  std::vector<double> out;
  std::istringstream lines(text);
  std::string line;
  int line_no = 0;
  while (std::getline(lines, line)) {
    ++line_no;
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    for (char& c : line) {
      if (c == ',' || c == ';' || c == '\t' || c == '[' || c == ']') c = ' ';
    }
    std::istringstream tokens(line);
    std::string tok;
    while (tokens >> tok) {
      // strtod, not stod: stod calls a subnormal such as 1e-320 out of range, but it is a number.
      errno = 0;
      char* end = nullptr;
      const double v = std::strtod(tok.c_str(), &end);
      if (end != tok.c_str() + tok.size()) {
        throw std::invalid_argument(origin + ":" + std::to_string(line_no) + ": '" + tok +
                                    "' is not a number");
      }
      if (errno == ERANGE && std::isinf(v)) {
        throw std::invalid_argument(origin + ":" + std::to_string(line_no) + ": '" + tok +
                                    "' is out of the range of a double");
      }
      out.push_back(v);
    }
  }
  return out;
}

namespace {

// Whether `space` is its preset as it is: the same parameters free and the same fixed values.
bool SameAsPreset(const quadsim::TuningSpace& space) {
  quadsim::TuningSpace preset;
  try {
    preset = quadsim::TuningSpace::Preset(space.preset());
  } catch (const std::invalid_argument&) {
    return false;
  }
  for (int i = 0; i < quadsim::kNumParams; ++i) {
    const quadsim::ParamSpec &a = space.Spec(i), &b = preset.Spec(i);
    if (a.fixed != b.fixed || (a.fixed && a.value != b.value)) return false;
  }
  return true;
}

}  // namespace

std::string ParameterFile(const quadsim::TuningSpace& space, const std::vector<double>& free) {
  std::ostringstream os;
  std::vector<double> values = free;
  std::vector<std::string> names = space.FreeNames();
  // A job that fixes, frees or re-fixes parameters of its preset has a free vector no reader can
  // place by the preset's name alone: the file then holds all 72 values, which every reader accepts.
  if (!SameAsPreset(space)) {
    const std::array<double, quadsim::kNumParams> full = space.Expand(free);
    values.assign(full.begin(), full.end());
    names.clear();
    for (int i = 0; i < quadsim::kNumParams; ++i) names.push_back(quadsim::ParamName(i));
    os << "# tuning space " << space.preset() << " with the job's overrides (" << free.size()
       << " free parameters): all " << quadsim::kNumParams << " values\n";
  } else {
    os << "# tuning space " << space.preset() << ", " << free.size() << " free parameters\n";
  }
  char buf[64];
  for (size_t i = 0; i < values.size(); ++i) {
    std::snprintf(buf, sizeof buf, "%.17g", values[i]);
    os << buf << "  # " << names[i] << "\n";
  }
  return os.str();
}

RiseTimeBound StepRiseBound(const quadsim::PlantParams& plant, double height_m) {
  RiseTimeBound b;
  b.horizontal_accel = plant.MaxThrust() / plant.mass_kg;
  b.vertical_accel = b.horizontal_accel - plant.gravity;
  const double k = (std::sqrt(1.8) - std::sqrt(0.2)) * std::sqrt(std::abs(height_m));
  b.horizontal_rise_s = b.horizontal_accel > 0 ? k / std::sqrt(b.horizontal_accel) : INFINITY;
  b.vertical_rise_s = b.vertical_accel > 0 ? k / std::sqrt(b.vertical_accel) : INFINITY;
  return b;
}

AttitudeRiseBound AttitudeStepRiseBound(const quadsim::PlantParams& plant, double height_rad) {
  AttitudeRiseBound b;
  const double w2 = plant.rotor_speed_max * plant.rotor_speed_max;
  // The most torque each axis can get: the rotors on its positive side at full speed, the others
  // stopped (for "+": l b Omega_max^2 and 2 d Omega_max^2).
  quadsim::Rotor r[quadsim::kMaxRotors];
  const int n = plant.Layout(r);
  double roll = 0, pitch = 0, yaw = 0;
  for (int i = 0; i < n; ++i) {
    roll += r[i].y_m > 0 ? r[i].y_m * r[i].thrust_coeff * w2 : 0.0;
    pitch += r[i].x_m < 0 ? -r[i].x_m * r[i].thrust_coeff * w2 : 0.0;
    yaw += r[i].sign > 0 ? r[i].torque_coeff * w2 : 0.0;
  }
  b.roll_pitch_accel = std::max(roll / plant.ixx, pitch / plant.iyy);  // the faster axis: a bound for both
  b.yaw_accel = yaw / plant.izz;
  const double k = (std::sqrt(1.8) - std::sqrt(0.2)) * std::sqrt(std::abs(height_rad));
  b.roll_pitch_rise_s = k / std::sqrt(b.roll_pitch_accel);
  b.yaw_rise_s = k / std::sqrt(b.yaw_accel);
  return b;
}

}  // namespace report

#include "report/svg_plot.h"

namespace report {

std::string TrajectorySvg(const std::vector<quadsim::TraceRow>& trace, const std::string& title) {
  std::vector<double> t;
  std::vector<double> ref[3], pos[3], att[3];
  for (const auto& r : trace) {
    t.push_back(r.t);
    for (int a = 0; a < 3; ++a) {
      ref[a].push_back(r.ref[a]);
      pos[a].push_back(r.state[a]);
      att[a].push_back(r.state[6 + a] * 57.29577951308232);
    }
  }
  std::vector<Chart> charts;
  const char* names[3] = {"x", "y", "z"};
  for (int a = 0; a < 3; ++a) {
    Chart c;
    c.title = title + ": " + names[a];
    c.x_label = "t [s]";
    c.y_label = std::string(names[a]) + " [m]";
    c.series = {{std::string(names[a]) + " reference", t, ref[a], true}, {names[a], t, pos[a], false}};
    charts.push_back(c);
  }
  Chart at;
  at.title = title + ": attitude";
  at.x_label = "t [s]";
  at.y_label = "angle [deg]";
  at.series = {{"phi", t, att[0]}, {"theta", t, att[1]}, {"psi", t, att[2]}};
  charts.push_back(at);
  return RenderSvg(charts);
}

}  // namespace report
