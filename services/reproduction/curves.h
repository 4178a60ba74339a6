// Convergence curves over seeds: tunebench's --curves CSV read back, and each algorithm's median
// and interquartile band drawn per generation. The experiment tools draw them (tunebench --plot,
// the reproduction report); nothing in the service does.
#pragma once

#include <string>
#include <vector>

#include "report/svg_plot.h"

namespace reproduction {

using report::Chart;

// Runs of one algorithm: runs[s][g] is the best f after generation x[g] of seed s.
struct AlgorithmCurves {
  std::string name;
  std::vector<double> x;
  std::vector<std::vector<double>> runs;
};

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

}  // namespace reproduction
