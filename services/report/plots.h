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

// The 3-D view alone, width x height pixels.
std::string Path3dSvg(const std::vector<quadsim::TraceRow>& trace, const std::string& title, int width = 640,
                      int height = 520);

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

// Runs of one algorithm: runs[s][g] is the best f after generation x[g] of seed s.
struct AlgorithmCurves {
  std::string name;
  std::vector<double> x;
  std::vector<std::vector<double>> runs;
};

// Quantile q in [0, 1] of the values, linear between order statistics (Hyndman-Fan type 7, as
// numpy's default). NaN when there are none.
double Quantile(std::vector<double> values, double q);

// Median and interquartile band across seeds per generation for every algorithm, on a log axis.
// Runs shorter than x (a run that stopped early) count with their last value.
Chart ConvergenceBandsChart(const std::vector<AlgorithmCurves>& algorithms, const std::string& title,
                            const std::string& x_label);
std::string ConvergenceBandsSvg(const std::vector<AlgorithmCurves>& algorithms, const std::string& title,
                                const std::string& x_label);

// Reads curves in tunebench's --curves CSV form (problem,algorithm,seed,generation,...,best_f,...):
// one AlgorithmCurves per algorithm, in order of first appearance. Throws std::invalid_argument
// naming the line when a row does not parse.
std::vector<AlgorithmCurves> ReadCurvesCsv(const std::string& text, const std::string& origin);

}  // namespace report
