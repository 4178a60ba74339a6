// Human and machine-readable renderings of simulation results, shared by quadsim and tunectl.
#pragma once

#include <string>
#include <vector>

#include "common/json_writer.h"
#include "quadsim/evaluate.h"
#include "quadsim/plant.h"

namespace report {

// The metrics and step segments as a JSON object (the stability analysis: stability_report.h) (written into `w`).
void WriteDetailedJson(common::JsonWriter& w, const quadsim::DetailedResult& r);
// The same as aligned text tables.
std::string DetailedTable(const quadsim::DetailedResult& r);
// Time series as CSV: t, reference, 12 states, applied (ft, tau), rotor speeds. Every `every`-th row.
// `rotors`: how many rotor-speed columns (the plant's NumRotors()).
void WriteTraceCsv(const std::string& path, const std::vector<quadsim::TraceRow>& trace, int every, int rotors = 4);
// Numbers separated by commas, spaces or newlines; '#' starts a comment. Throws
// std::invalid_argument naming the token that is not a number.
std::vector<double> ParseNumberList(const std::string& text, const std::string& origin);
// A parameter file in the form quadsim reads: a comment naming each value, then the values (the
// free ones, or all 72 when the space fixes or frees parameters of its preset).
std::string ParameterFile(const quadsim::TuningSpace& space, const std::vector<double>& free);

// The smallest 10-90 % rise time of a step of height h from rest that the plant's limits allow.
// With the acceleration bounded by a_max the vehicle covers 10 % and 90 % of h at the earliest at
// sqrt(0.2 h / a_max) and sqrt(1.8 h / a_max), so rise >= (sqrt(1.8) - sqrt(0.2)) sqrt(h / a_max).
// The rotors give at most T_max = 4 b Omega_max^2: horizontally, at any tilt, a <= T_max / m;
// vertically a <= T_max / m - g. Drag and the attitude loop's lag only slow a rise further.
struct RiseTimeBound {
  double horizontal_accel = 0, vertical_accel = 0;  // [m/s^2]
  double horizontal_rise_s = 0, vertical_rise_s = 0;
};
RiseTimeBound StepRiseBound(const quadsim::PlantParams& plant, double height_m = 1.0);

// The same bound for the attitude loop's step of height_rad: one rotor at Omega_max and its
// opposite stopped give at most l b Omega_max^2 of roll or pitch torque, two rotors against the
// other two at most 2 d Omega_max^2 of yaw torque (a rotation about one axis from rest, where the
// gyroscopic and cross-coupling terms vanish); divided by the inertia (the smaller of Ixx and
// Iyy for roll and pitch) that bounds the angular acceleration, and the rise as above.
struct AttitudeRiseBound {
  double roll_pitch_accel = 0, yaw_accel = 0;  // [rad/s^2]
  double roll_pitch_rise_s = 0, yaw_rise_s = 0;
};
AttitudeRiseBound AttitudeStepRiseBound(const quadsim::PlantParams& plant, double height_rad);

}  // namespace report

namespace report {
// Reference and response of x, y, z and the attitude over time, as an SVG picture.
std::string TrajectorySvg(const std::vector<quadsim::TraceRow>& trace, const std::string& title);
}  // namespace report
