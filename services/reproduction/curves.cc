#include "reproduction/curves.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>
#include <stdexcept>

namespace reproduction {

using report::Band;
using report::RenderSvg;
using report::Series;

namespace {

// Quantile q in [0, 1] of the values, linear between order statistics (Hyndman-Fan type 7, as
// numpy's default), over the values that are numbers: a band is drawn where some seeds have no
// value yet. NaN when there are none (stats::Quantile refuses both).
double Quantile(std::vector<double> v, double q) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return std::isnan(x); }), v.end());
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const double h = (static_cast<double>(v.size()) - 1) * std::clamp(q, 0.0, 1.0);
  const size_t i = static_cast<size_t>(std::floor(h));
  if (i + 1 >= v.size()) return v.back();
  return v[i] + (h - static_cast<double>(i)) * (v[i + 1] - v[i]);
}

}  // namespace

Chart ConvergenceBandsChart(const std::vector<AlgorithmCurves>& algorithms, const std::string& title,
                            const std::string& x_label) {
  Chart c;
  c.title = title;
  c.x_label = x_label;
  c.y_label = "best f";
  c.log_y = true;
  for (size_t a = 0; a < algorithms.size(); ++a) {
    const auto& alg = algorithms[a];
    Series med{alg.name + " median", alg.x, {}, false, static_cast<int>(a)};
    c.notes.push_back(alg.name + ": " + std::to_string(alg.runs.size()) + " seeds");
    Band iqr;
    iqr.name = alg.name + " 25-75 %";
    iqr.x = alg.x;
    iqr.colour = static_cast<int>(a);
    for (size_t g = 0; g < alg.x.size(); ++g) {
      std::vector<double> at;
      for (const auto& run : alg.runs) {
        if (!run.empty()) at.push_back(g < run.size() ? run[g] : run.back());
      }
      med.y.push_back(Quantile(at, 0.5));
      iqr.lo.push_back(Quantile(at, 0.25));
      iqr.hi.push_back(Quantile(at, 0.75));
    }
    c.series.push_back(med);
    c.bands.push_back(iqr);
  }
  return c;
}

std::string ConvergenceBandsSvg(const std::vector<AlgorithmCurves>& algorithms, const std::string& title,
                                const std::string& x_label) {
  return RenderSvg({ConvergenceBandsChart(algorithms, title, x_label)}, 960, 420);
}

std::vector<AlgorithmCurves> ReadCurvesCsv(const std::string& text, const std::string& origin) {
  std::istringstream in(text);
  std::string line;
  int line_no = 0, col_alg = -1, col_seed = -1, col_gen = -1, col_best = -1;
  std::vector<AlgorithmCurves> out;
  std::map<std::string, size_t> index;
  std::map<std::pair<std::string, std::string>, size_t> run_of;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty()) continue;
    std::vector<std::string> cells;
    std::stringstream ls(line);
    for (std::string cell; std::getline(ls, cell, ',');) cells.push_back(cell);
    if (col_alg < 0) {
      for (int i = 0; i < static_cast<int>(cells.size()); ++i) {
        if (cells[i] == "algorithm") col_alg = i;
        if (cells[i] == "seed") col_seed = i;
        if (cells[i] == "generation") col_gen = i;
        if (cells[i] == "best_f") col_best = i;
      }
      if (col_alg < 0 || col_seed < 0 || col_gen < 0 || col_best < 0) {
        throw std::invalid_argument(origin + ":1: the header lacks algorithm, seed, generation or best_f");
      }
      continue;
    }
    const int need = std::max({col_alg, col_seed, col_gen, col_best});
    if (static_cast<int>(cells.size()) <= need) {
      throw std::invalid_argument(origin + ":" + std::to_string(line_no) + ": too few columns");
    }
    double gen = 0, best = 0;
    try {
      gen = std::stod(cells[col_gen]);
      best = std::stod(cells[col_best]);
    } catch (const std::exception&) {
      throw std::invalid_argument(origin + ":" + std::to_string(line_no) + ": generation or best_f is not a number");
    }
    const std::string& alg = cells[col_alg];
    auto [it, fresh] = index.try_emplace(alg, out.size());
    if (fresh) out.push_back(AlgorithmCurves{alg, {}, {}});
    AlgorithmCurves& ac = out[it->second];
    auto [rit, rfresh] = run_of.try_emplace({alg, cells[col_seed]}, ac.runs.size());
    if (rfresh) ac.runs.emplace_back();
    auto& run = ac.runs[rit->second];
    if (run.size() >= ac.x.size()) ac.x.push_back(gen);
    run.push_back(best);
  }
  return out;
}

}  // namespace reproduction
