// Engineering plots of one simulation (path, tracking error, control inputs and rotor speeds) and
// the convergence of several algorithms across seeds, as SVG pictures built on svg_plot.h.
#pragma once

#include <string>
#include <vector>

#include "quadsim/evaluate.h"
#include "quadsim/plant.h"
#include "report/svg_plot.h"

namespace report {

// The flown path against the reference: a 3-D view (isometric) beside its x-y, y-z and x-z
// projections at equal scale.
std::string PathSvg(const std::vector<quadsim::TraceRow>& trace, const std::string& title);

// Settling band per axis [m]: 2 % of the largest step of that axis when the trajectory has
// steps (Table 3's band), else 2 % of the reference's peak-to-peak range; 0 when the axis does not
// move.
std::array<double, 3> SettlingBands(const std::vector<quadsim::TraceRow>& trace,
                                    const std::vector<quadsim::StepSegmentMetrics>& steps);

// Tracking error e = reference - position per axis over time, with the settling band shaded.
std::string TrackingErrorSvg(const std::vector<quadsim::TraceRow>& trace,
                             const std::vector<quadsim::StepSegmentMetrics>& steps, const std::string& title);

// Applied thrust and torques with the mixer's limits, and the four rotor speeds with Omega_max
// and the hover speed.
std::string ControlInputsSvg(const std::vector<quadsim::TraceRow>& trace, const quadsim::PlantParams& plant,
                             const std::string& title);

}  // namespace report
