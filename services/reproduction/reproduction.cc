#include "reproduction/reproduction.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <tuple>

#include "jobspec/jobspec.h"
#include "quadsim/scenario.h"
#include "quadsim/tuning_space.h"
#include "report/report.h"
#include "stability/stability.h"
#include "stats/stats.h"

namespace reproduction {

using namespace report;  // the product's tables, plots and limits, which the report shows
namespace {

namespace fs = std::filesystem;

// The paper's numbers (Priya & Kamlu 2023), as printed.
// Table 3, rise times of the x, y and z steps: DGWOA and the reference method [4].
struct PaperRise {
  const char* axis;
  double dgwoa_s, reference_s;
  double abstract_percent;  // the abstract's "(z, y, x) improved by 92.87, 96.95, 99.69 %"
};
constexpr PaperRise kPaperRise[] = {
    {"z", 48.294e-3, 0.677, 92.87},
    {"y", 47.867e-3, 1.572, 96.95},
    {"x", 3.553e-3, 1.15, 99.69},
};
// Fig. 4 and section V: the iteration at which each algorithm converges.
// Table 4: ITAE of x, y and z per algorithm.
constexpr struct {
  const char* algorithm;
  double itae[3];
} kPaperItae[] = {{"gwo", {0.0136, 270, 8.699}}, {"pso", {0.0321, 301, 8.689}}, {"dgwoa", {0.0263, 263, 8.06}}};
// Table 4's row of the reference method [4].
constexpr double kReferenceItae[3] = {14.285931, 7.498694, 0.059225};
// Table 3: rise time [s], settling time [s] and overshoot [%] of x, y, z, phi, theta and psi per
// algorithm.
constexpr struct {
  const char* algorithm;
  double rise[6], settling[6], overshoot[6];
} kPaperSteps[] = {
    {"pso",
     {1.988e-3, 143.25e-3, 1.921e-3, 1.921e-3, 1.05914e-3, 1.117},
     {0.12, 2.3, 8.8, 2.507e-3, 0.95, 15.6125},
     {0.502, 44.203, 0.556, 0.5, 14.368, 10.556}},
    {"gwo",
     {3.678e-3, 10.566e-3, 86.726e-3, 2.492e-3, 19.25e-3, 102.03e-3},
     {0.755, 0.755, 1.206, 3.304e-3, 0.625, 2.25},
     {0.447, 2.66, 0.505, 0.386, 3.804, 3.646}},
    {"dgwoa",
     {3.553e-3, 47.867e-3, 48.294e-3, 3.2292e-3, 7.543e-3, 16.637e-3},
     {1.53, 1.21, 1.688, 0.311, 1.71, 0.38},
     {1.3068, 1.3068, 1.4368, 1.3068, 1.46, 1.4368}},
};

// Section V: mean and standard deviation of the objective and the computation time per algorithm.
constexpr struct {
  const char* algorithm;
  double mean, std, seconds;
} kPaperObjective[] = {{"dgwoa", 2.7379, 0.0796, 0.1456}, {"gwo", 3.8135, 0.081, 0.1726}, {"pso", 4.6513, 0.0733, 1.6483}};

// The fixed bar of "evaluations to target": about 1.4 times the best f of Case 1 under the paper's
// objective at Table 6's budget (docs/optimizers.md), reached by a good run but not by a poor one.
constexpr double kTarget = 60;
// Fig. 9's recovery: back within 1 cm of the undisturbed flight.
constexpr double kWindBand = 0.01;

constexpr struct {
  const char* algorithm;
  int iteration;
} kPaperConvergence[] = {{"dgwoa", 7}, {"gwo", 15}, {"pso", 30}};

// A run's files are kilobytes; they are read through the project's capped reader (16 MiB).
std::string Read(const fs::path& p) { return jobspec::ReadFile(p.string()); }

std::string Fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

std::string Upper(std::string s) {
  for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

const AlgorithmCurves* CurvesOf(const ExperimentData& e, const std::string& algorithm) {
  for (const auto& c : e.curves) {
    if (c.name == algorithm) return &c;
  }
  return nullptr;
}

std::string MedianIqr(std::vector<double> v, const char* f = "%.4g") {
  if (v.empty()) return "-";
  const stats::Quartiles q = stats::QuartilesOf(v);
  return Fmt(f, q.median) + " [" + Fmt(f, q.q1) + ", " + Fmt(f, q.q3) + "]";
}

// The height of the attitude steps of Table 3's phi, theta and psi rows: well inside the tilt
// clamp (0.5 rad), small enough that the inner loop acts nearly linearly.
constexpr double kAttitudeStep = 0.1;  // [rad]

// What the report measures of one tuned gain set, flown again on the model.
struct Flown {
  std::array<double, 3> itae{};  // Case 1, x y z (Table 4)
  // The first step of each axis on Case 3 (Table 3's position rows) and the attitude loop's own
  // step of kAttitudeStep in phi, theta, psi (its attitude rows): rise, settling, overshoot.
  std::array<double, 6> rise{}, settling{}, overshoot{};
  double energy = 0, saturation = 0;  // Case 1 (Fig. 8)
  // Fig. 9: the paper's wind pulses (x at 30 s, y at 80 s): the largest deviation from the same
  // flight without wind, and the time from the pulse's start until it stays within kWindBand.
  std::array<double, 2> wind_peak{}, wind_recovery{};
  // Fig. 9's noise (spec §3's preset on every measurement, one fixed sequence): the RMS distance of
  // the position from the same flight without noise, and the energy E it costs.
  double noise_rms = 0, noise_energy = 0;
  // The held-out scenarios of robust tuning (Case 1 and Case 3 with the paper's wind and noise):
  // ITAE sum x + y + z of each, the largest step overshoot on Case 3, and how many diverged.
  std::array<double, 2> holdout_itae{};
  double holdout_overshoot = 0;
  int holdout_diverged = 0;
  // What an engineer checks before flying it: the overshoot of Case 1's own x step, the closed
  // loop at hover (spectral abscissa, least damping ratio), and a 3 m step (diverged or not, and
  // its largest overshoot).
  double case1_x_overshoot = 0;
  double hover_abscissa = 0, hover_damping = 0;
  bool step3m_ok = false;
  double step3m_overshoot = 0;
};

// The scenarios the gains are flown on, prepared once, under the controller options the gains
// were tuned with.
struct Flights {
  explicit Flights(const quadsim::ControllerOptions& co)
      : helical(quadsim::Prepare(With(quadsim::PresetScenario("helical"), co))),
        square(quadsim::Prepare(With(quadsim::PresetScenario("square"), co))),
        windy_sc(With(quadsim::PresetScenario("helical"), co)),
        noisy_sc(With(quadsim::PresetScenario("helical"), co)) {
    windy_sc.wind = quadsim::PaperWindPulses();
    windy = quadsim::Prepare(windy_sc);
    noisy_sc.noise = quadsim::PaperNoise(1);
    noisy = quadsim::Prepare(noisy_sc);
    for (const char* preset : {"helical", "square"}) {
      quadsim::Scenario h = With(quadsim::PresetScenario(preset), co);
      h.wind = quadsim::PaperWindPulses();
      h.noise = quadsim::PaperNoise(1);
      holdout.push_back(quadsim::Prepare(h));
    }
    // deploy/scenarios/step-3m.textproto: 3 m along x and 1 m up at t = 0, 40 s.
    quadsim::Scenario big = With(quadsim::PresetScenario("helical"), co);
    for (auto& a : big.trajectory.axis) a = quadsim::AxisReference{};
    quadsim::TrajectoryTerm step;
    step.kind = quadsim::TrajectoryTerm::Kind::kStep;
    step.amplitude = 3;
    big.trajectory.axis[0].terms = {step};
    step.amplitude = 1;
    big.trajectory.axis[2].terms = {step};
    big.t_final_s = 40;
    step3m = quadsim::Prepare(big);
  }
  static quadsim::Scenario With(quadsim::Scenario s, const quadsim::ControllerOptions& co) {
    s.controller = co;
    return s;
  }
  std::shared_ptr<const quadsim::PreparedScenario> helical, square;
  quadsim::Scenario windy_sc, noisy_sc;
  std::shared_ptr<const quadsim::PreparedScenario> windy, noisy;
  std::vector<std::shared_ptr<const quadsim::PreparedScenario>> holdout;
  std::shared_ptr<const quadsim::PreparedScenario> step3m;
};

Flown Fly(const Flights& fl, const quadsim::Params& p) {
  Flown out;
  const quadsim::DetailedResult calm = quadsim::EvaluateDetailed(*fl.helical, p, true);
  const quadsim::Metrics& m = calm.metrics;
  for (int a = 0; a < 3; ++a) out.itae[a] = m.itae[a];
  out.energy = m.energy;
  out.saturation = m.saturation_fraction;
  const quadsim::DetailedResult gust = quadsim::EvaluateDetailed(*fl.windy, p, true);
  const auto& wind = fl.windy_sc.wind;
  for (int k = 0; k < 2; ++k) {
    const quadsim::WindPulse& w = wind[k];
    const int axis = w.force_W[0] != 0 ? 0 : 1;
    const double t_end = k + 1 < static_cast<int>(wind.size()) ? wind[k + 1].start_s : 1e300;
    double peak = 0, last_out = w.start_s;
    const size_t n = std::min(calm.trace.size(), gust.trace.size());
    for (size_t i = 0; i < n; ++i) {
      const double t = calm.trace[i].t;
      if (t < w.start_s || t >= t_end) continue;
      const double dev = std::abs(gust.trace[i].state[axis] - calm.trace[i].state[axis]);
      peak = std::max(peak, dev);
      if (dev > kWindBand) last_out = t;
    }
    out.wind_peak[k] = gust.metrics.status == quadsim::SimStatus::kOk ? peak : NAN;
    out.wind_recovery[k] = gust.metrics.status == quadsim::SimStatus::kOk ? last_out - w.start_s : NAN;
  }
  const quadsim::DetailedResult noisy = quadsim::EvaluateDetailed(*fl.noisy, p, true);
  if (noisy.metrics.status == quadsim::SimStatus::kOk && calm.metrics.status == quadsim::SimStatus::kOk) {
    const size_t n = std::min(calm.trace.size(), noisy.trace.size());
    double sum = 0;
    for (size_t i = 0; i < n; ++i) {
      for (int a = 0; a < 3; ++a) sum += std::pow(noisy.trace[i].state[a] - calm.trace[i].state[a], 2);
    }
    out.noise_rms = n ? std::sqrt(sum / static_cast<double>(n)) : NAN;
    out.noise_energy = noisy.metrics.energy;
  } else {
    out.noise_rms = out.noise_energy = NAN;
  }
  std::array<bool, 3> seen{};
  out.rise.fill(NAN);
  out.settling.fill(NAN);
  out.overshoot.fill(NAN);
  auto keep = [&](int row, const quadsim::StepSegmentMetrics& st) {
    out.rise[row] = st.rise_time_s >= 0 ? st.rise_time_s : NAN;
    out.settling[row] = st.settling_time_s >= 0 ? st.settling_time_s : NAN;
    out.overshoot[row] = st.overshoot_pct;
  };
  for (const quadsim::StepSegmentMetrics& st : quadsim::EvaluateDetailed(*fl.square, p, false).steps) {
    if (st.axis > 2 || seen[st.axis]) continue;
    seen[st.axis] = true;
    keep(st.axis, st);
  }
  for (int a = 0; a < 3; ++a) {
    keep(3 + a, quadsim::AttitudeStep(p, fl.helical->scenario.plant, fl.helical->scenario.controller, a, kAttitudeStep));
  }
  out.case1_x_overshoot = NAN;
  for (const quadsim::StepSegmentMetrics& st : calm.steps) {
    if (st.axis == 0) {
      out.case1_x_overshoot = st.overshoot_pct;
      break;
    }
  }
  const stability::LinearAnalysis hover = stability::LinearizeAtHover(fl.helical->scenario, p);
  out.hover_abscissa = hover.spectral_abscissa;
  out.hover_damping = hover.min_damping_ratio;
  const quadsim::Metrics big = quadsim::EvaluateOne(*fl.step3m, p);
  out.step3m_ok = big.status == quadsim::SimStatus::kOk;
  out.step3m_overshoot = out.step3m_ok ? big.max_overshoot_pct : NAN;
  for (size_t h = 0; h < fl.holdout.size(); ++h) {
    const quadsim::Metrics hm = quadsim::EvaluateOne(*fl.holdout[h], p);
    const bool ok = hm.status == quadsim::SimStatus::kOk;
    out.holdout_itae[h] = ok ? hm.itae[0] + hm.itae[1] + hm.itae[2] : NAN;
    out.holdout_diverged += ok ? 0 : 1;
    if (h == 1) out.holdout_overshoot = ok ? hm.max_overshoot_pct : NAN;
  }
  return out;
}

using FlownByArm = std::map<std::string, std::map<std::uint64_t, Flown>>;

// Each experiment's runs flown once, whichever sections and the per-run table need them, each arm
// under the controller options of the job it was tuned with.
class FlownCache {
 public:
  const FlownByArm& Of(const ExperimentData& e) {
    auto it = by_experiment_.find(e.name);
    if (it == by_experiment_.end()) {
      FlownByArm flown;
      for (const auto& [key, p] : e.params) {
        const auto c = e.controller.find(key.first);
        flown[key.first][key.second] = Fly(FlightsFor(c == e.controller.end() ? quadsim::ControllerOptions{} : c->second), p);
      }
      it = by_experiment_.emplace(e.name, std::move(flown)).first;
    }
    return it->second;
  }
  const Flown* Find(const std::string& experiment, const std::string& arm, std::uint64_t seed) const {
    const auto e = by_experiment_.find(experiment);
    if (e == by_experiment_.end() || !e->second.count(arm)) return nullptr;
    const auto r = e->second.at(arm).find(seed);
    return r == e->second.at(arm).end() ? nullptr : &r->second;
  }

 private:
  const Flights& FlightsFor(const quadsim::ControllerOptions& co) {
    std::string key = std::string(quadsim::FeedforwardName(co.feedforward)) + " " +
                      quadsim::AntiWindupName(co.anti_windup) + " " + Fmt("%.17g", co.tilt_max_rad) + " " +
                      std::to_string(co.control_divider);
    for (double v : co.integral_max) key += " " + Fmt("%.17g", v);
    auto it = flights_.find(key);
    if (it == flights_.end()) it = flights_.emplace(key, std::make_unique<Flights>(co)).first;
    return *it->second;
  }
  std::map<std::string, std::unique_ptr<Flights>> flights_;
  std::map<std::string, FlownByArm> by_experiment_;
};

// "a / b / c": the median rise time of one Table 3 row for DGWOA, GWO and PSO, in ms.
std::string MedianOfRow(const std::map<std::string, std::map<std::uint64_t, Flown>>& flown,
                        const std::vector<std::string>& algs, int row) {
  std::string out;
  for (const char* a : {"dgwoa", "gwo", "pso"}) {
    std::vector<double> v;
    if (flown.count(a) && std::find(algs.begin(), algs.end(), a) != algs.end()) {
      for (const auto& [seed, fl] : flown.at(a)) {
        if (!std::isnan(fl.rise[row])) v.push_back(fl.rise[row]);
      }
    }
    out += (out.empty() ? "" : " / ") + (v.empty() ? std::string("-") : Fmt("%.0f", 1e3 * stats::Median(v)));
  }
  return out + " ms";
}

// The benchmark functions, origin-centred (Fn) and shifted and rotated (Fnsr): median final f per
// algorithm, the best of each row in bold, and how often each algorithm is best. Returns the wall
// time of its runs.
double BenchmarkSection(const ExperimentData& e, int seeds_planned, std::ostringstream& md,
                        std::ostringstream& summary) {
  std::map<std::pair<std::string, std::string>, std::vector<double>> f;  // (problem, algorithm) -> runs
  std::vector<std::string> problems, algs;
  double wall = 0;
  for (const bench::SeedRun& r : e.runs) {
    if (std::find(problems.begin(), problems.end(), r.problem) == problems.end()) problems.push_back(r.problem);
    if (std::find(algs.begin(), algs.end(), r.algorithm) == algs.end()) algs.push_back(r.algorithm);
    f[{r.problem, r.algorithm}].push_back(r.f);
    wall += r.wall_s;
  }
  size_t fewest = SIZE_MAX;
  for (const auto& [k, v] : f) fewest = std::min(fewest, v.size());
  const bool complete = fewest >= static_cast<size_t>(seeds_planned) && algs.size() >= 3;
  std::vector<std::string> plain;
  for (const auto& p : problems) {
    if (p.size() < 2 || p.compare(p.size() - 2, 2, "sr") != 0) plain.push_back(p);
  }
  md << "## " << e.name << (complete ? "" : " (incomplete)") << "\n\n"
     << "The benchmark functions as the paper's field uses them (origin-centred) and shifted and rotated "
     << "(`F1sr`-`F13sr`: the minimiser moved to a fixed random point inside the box and the function turned, "
     << "docs/optimizers.md), " << fewest << " seeds each; median final f, the best of each row in bold.\n\n"
     << "| function |";
  for (const auto& a : algs) md << " " << Upper(a) << " |";
  md << " shifted and rotated:";
  for (const auto& a : algs) md << " " << Upper(a) << " |";
  md << "\n|---|";
  for (size_t k = 0; k < 2 * algs.size(); ++k) md << "---|";
  md << "\n";
  std::map<std::string, int> wins, wins_sr;
  auto row = [&](const std::string& p, std::map<std::string, int>& w) {
    double best = INFINITY;
    for (const auto& a : algs) {
      if (f.count({p, a})) best = std::min(best, stats::Median(f[{p, a}]));
    }
    for (const auto& a : algs) {
      if (!f.count({p, a})) {
        md << " - |";
        continue;
      }
      const double m = stats::Median(f[{p, a}]);
      if (m == best) ++w[a];
      md << " " << (m == best ? "**" + Fmt("%.3g", m) + "**" : Fmt("%.3g", m)) << " |";
    }
  };
  for (const auto& p : plain) {
    md << "| " << p << " |";
    row(p, wins);
    if (std::find(problems.begin(), problems.end(), p + "sr") != problems.end()) {
      row(p + "sr", wins_sr);
    } else {
      for (size_t k = 0; k < algs.size(); ++k) md << " |";
    }
    md << "\n";
  }
  auto counts = [&](std::map<std::string, int>& w) {
    std::string out;
    for (const auto& a : algs) out += (out.empty() ? "" : ", ") + Upper(a) + " " + std::to_string(w[a]);
    return out;
  };
  md << "\nBest median per row (ties count for each): origin-centred " << counts(wins) << "; shifted and rotated "
     << counts(wins_sr) << ". Per-seed values: `" << e.name << "/` in the data folder.\n\n";
  const bool pso_sr = wins_sr["pso"] > wins_sr["dgwoa"] && wins_sr["pso"] > wins_sr["gwo"];
  summary << "| The premise: PSO explores poorly and GWO sticks in local optima; DGWOA overcomes both | DGWOA better "
          << "than GWO and PSO | best median of " << plain.size() << " benchmark functions: origin-centred "
          << counts(wins) << "; shifted and rotated " << counts(wins_sr) << " | "
          << (!complete ? "incomplete"
              : pso_sr  ? "not supported: away from the origin PSO is best, and GWO's lead on the origin-centred "
                          "functions comes from its pull towards the origin"
                        : "see the section")
          << " |\n";
  return wall;
}

// Table 3's rows (the first steps of x, y, z on Case 3, and the attitude steps) per algorithm:
// the medians over the runs, with the paper's values beside when `with_paper`.
void Table3Rows(const FlownByArm& flown, const std::vector<std::string>& algs, bool with_paper, std::ostringstream& md) {
  const char* kRow[6] = {"x", "y", "z", "phi", "theta", "psi"};
  md << (with_paper ? "| algorithm | axis | rise (paper) | settling (paper) | overshoot (paper) |\n"
                    : "| algorithm | axis | rise | settling | overshoot |\n")
     << "|---|---|---|---|---|\n";
  for (const auto& a : algs) {
    if (!flown.count(a)) continue;
    const auto* paper = &kPaperSteps[0];
    for (const auto& row : kPaperSteps) {
      if (a == row.algorithm) paper = &row;
    }
    for (int ax = 0; ax < 6; ++ax) {
      std::vector<double> r, st, ov;
      for (const auto& [seed, fl] : flown.at(a)) {
        if (!std::isnan(fl.rise[ax])) r.push_back(fl.rise[ax]);
        if (!std::isnan(fl.settling[ax])) st.push_back(fl.settling[ax]);
        if (!std::isnan(fl.overshoot[ax])) ov.push_back(fl.overshoot[ax]);
      }
      auto cell = [&](const std::vector<double>& v, const char* f, double paper_value) {
        std::string c = v.empty() ? "-" : Fmt(f, stats::Median(v));
        return with_paper ? c + " (" + Fmt(f, paper_value) + ")" : c;
      };
      md << "| " << Upper(a) << " | " << kRow[ax] << " | " << cell(r, "%.3g s", paper->rise[ax]) << " | "
         << cell(st, "%.3g s", paper->settling[ax]) << " | " << cell(ov, "%.3g %%", paper->overshoot[ax]) << " |\n";
    }
  }
  md << "\n";
}

// Runs grouped by arm (the run's variant: an algorithm, or a named variant), in order of appearance.
struct Arms {
  std::vector<std::string> names;
  std::map<std::string, std::vector<const bench::SeedRun*>> runs;
  size_t fewest = 0;
  double wall_s = 0;
};
Arms ArmsOf(const ExperimentData& e) {
  Arms a;
  for (const bench::SeedRun& r : e.runs) {
    if (!a.runs.count(r.variant)) a.names.push_back(r.variant);
    a.runs[r.variant].push_back(&r);
    a.wall_s += r.wall_s;
  }
  a.fewest = a.names.empty() ? 0 : SIZE_MAX;
  for (const auto& n : a.names) a.fewest = std::min(a.fewest, a.runs[n].size());
  return a;
}

std::string Incomplete(const Arms& a, int seeds_planned) {
  return a.fewest >= static_cast<size_t>(seeds_planned)
             ? ""
             : " (incomplete: " + std::to_string(a.fewest) + " of " + std::to_string(seeds_planned) +
                   " runs of some arm so far)";
}

// The table of final f per arm against `reference`: median [IQR], mean, std, best, worst, runs above
// 200, Wilcoxon (paired by seed) and Mann-Whitney p (Holm), A12 and the median wall time.
std::vector<bench::Summary> ArmsTable(const ExperimentData& e, const Arms& arms, const std::string& reference,
                                      std::ostringstream& md) {
  const std::vector<bench::Summary> cmp = bench::Compare(e.runs, 200, reference, true);
  md << "| arm | runs | median f [IQR] | mean | std | best | worst | runs above 200 | p Wilcoxon (Holm) | "
        "p Mann-Whitney (Holm) | A12 | median wall time |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const bench::Summary& s : cmp) {
    std::vector<double> walls;
    for (const auto* r : arms.runs.at(s.variant)) walls.push_back(r->wall_s);
    md << "| " << Upper(s.variant) << " | " << s.runs << " | " << Fmt("%.4g", s.median) << " [" << Fmt("%.4g", s.q1)
       << ", " << Fmt("%.4g", s.q3) << "] | " << Fmt("%.4g", s.mean) << " | " << Fmt("%.3g", s.std) << " | "
       << Fmt("%.4g", s.best) << " | " << Fmt("%.4g", s.worst) << " | " << s.above << " | "
       << (s.reference ? "-" : Fmt("%.3g", s.p_wilcoxon_holm)) << " | "
       << (s.reference ? "-" : Fmt("%.3g", s.p_mann_whitney_holm)) << " | "
       << (s.reference ? "-" : Fmt("%.2f", s.a12)) << " | " << Fmt("%.1f", stats::Median(walls)) << " s |\n";
  }
  md << "\n";
  return cmp;
}

// "lower / higher / no significant difference (p, A12)" of one arm against the reference.
std::string AgainstReference(const bench::Summary& s, const bench::Summary& ref, const std::string& who) {
  const bool sig = s.p_wilcoxon_holm < 0.05;
  return Upper(s.variant) + ": " +
         (sig ? (s.median < ref.median ? "lower than " + who : "higher than " + who) : "no significant difference") +
         " (median " + Fmt("%.4g", s.median) + ", p " + Fmt("%.2g", s.p_wilcoxon_holm) + ", A12 " + Fmt("%.2f", s.a12) +
         ")";
}

// A convergence picture of the arms, median and interquartile band per generation.
void ConvergencePicture(const ExperimentData& e, const std::string& plan, const std::string& title,
                        const fs::path& img_dir, std::ostringstream& md) {
  if (e.curves.empty()) return;
  const std::string svg_name = "repro-" + plan + "-" + e.name + "-convergence.svg";
  WriteTextFile((img_dir / svg_name).string(), ConvergenceBandsSvg(e.curves, title, "generation"));
  md << "![" << title << "](img/" << svg_name.substr(0, svg_name.size() - 4) << ".png)\n\n"
     << "(SVG: [img/" << svg_name << "](img/" << svg_name << "))\n\n";
}

std::string Budget(const ExperimentData& e) {
  if (e.runs.empty()) return "";
  const int g = e.runs.front().generations;
  const auto pop = g > 0 ? e.runs.front().evaluations / static_cast<std::uint64_t>(g) : 0;
  return std::to_string(pop) + " x " + std::to_string(g) + " (" + std::to_string(e.runs.front().evaluations) +
         " evaluations per run" + (e.runs.front().evaluations < 10000 ? ", below Table 6's 10,000" : "") + ")";
}

// Cases 2 and 3: does DGWOA reach the lowest tracking error there too?
void OtherCaseSection(const ExperimentData& e, const std::string& label, const std::string& plan, int seeds_planned,
                      const fs::path& img_dir, FlownCache& flights, std::ostringstream& md,
                      std::ostringstream& summary) {
  const Arms arms = ArmsOf(e);
  const bool complete = arms.fewest >= static_cast<size_t>(seeds_planned);
  md << "## " << e.name << Incomplete(arms, seeds_planned) << "\n\n"
     << label << " with the paper's objective (ITAE, eq. 29), at " << Budget(e) << ", the same initial population "
     << "for every algorithm of a seed. The paper says DGWOA follows this path with the least error. Final f "
     << "(the ITAE sum on this case) against DGWOA:\n\n";
  const std::vector<bench::Summary> cmp = ArmsTable(e, arms, "dgwoa", md);
  ConvergencePicture(e, plan, label + ", paper objective: best f, median and interquartile band", img_dir, md);
  md << "**Table 3 for the gains tuned on this case**: the first step of each axis on Case 3 and the attitude "
     << "steps of " << Fmt("%.1f", kAttitudeStep) << " rad, as for Case 1 above; medians over the runs.\n\n";
  Table3Rows(flights.Of(e), arms.names, false, md);
  const bench::Summary* ref = nullptr;
  for (const auto& s : cmp) {
    if (s.reference) ref = &s;
  }
  bool lowest = ref != nullptr, beaten = false;
  std::string each;
  for (const auto& s : cmp) {
    if (s.reference || !ref) continue;
    const bool sig = s.p_wilcoxon_holm < 0.05;
    lowest = lowest && sig && ref->median < s.median;
    beaten = beaten || (sig && s.median < ref->median);
    each += (each.empty() ? "" : "; ") + AgainstReference(s, *ref, "DGWOA");
  }
  summary << "| " << label << ": DGWOA follows the path with the least error | DGWOA lowest | median f DGWOA "
          << (ref ? Fmt("%.4g", ref->median) : "-") << "; " << each << "; " << Budget(e) << " | "
          << (!complete ? "incomplete"
              : lowest  ? "reproduced at this budget"
              : beaten  ? "not reproduced: another algorithm ends significantly lower"
                        : "in part: DGWOA is not significantly lower than every other")
          << " |\n";
}

// Wilcoxon (paired by seed, when both arms have the seed) or Mann-Whitney p, and A12, of one
// per-run quantity of arm `b` against arm `a` (A12 below 0.5: b tends to be lower).
struct Pairwise {
  double median_a = NAN, median_b = NAN, p = NAN, a12 = NAN;
  size_t n_a = 0, n_b = 0;
};
Pairwise ComparePerRun(const std::map<std::uint64_t, double>& a, const std::map<std::uint64_t, double>& b, bool paired) {
  Pairwise out;
  std::vector<double> va, vb, pa, pb;
  for (const auto& [seed, v] : a) {
    if (!std::isnan(v)) va.push_back(v);
  }
  for (const auto& [seed, v] : b) {
    if (std::isnan(v)) continue;
    vb.push_back(v);
    auto it = a.find(seed);
    if (it != a.end() && !std::isnan(it->second)) {
      pa.push_back(it->second);
      pb.push_back(v);
    }
  }
  out.n_a = va.size();
  out.n_b = vb.size();
  if (va.empty() || vb.empty()) return out;
  out.median_a = stats::Median(va);
  out.median_b = stats::Median(vb);
  out.a12 = stats::VarghaDelaneyA12(vb, va);
  if (paired && pa.size() >= 2) {
    out.p = stats::WilcoxonSignedRank(pb, pa).p;
  } else if (va.size() >= 2 && vb.size() >= 2) {
    out.p = stats::MannWhitneyU(vb, va).p;
  }
  return out;
}

using FlownRuns = std::map<std::uint64_t, Flown>;
std::map<std::uint64_t, double> Column(const FlownRuns& runs, const std::function<double(const Flown&)>& get) {
  std::map<std::uint64_t, double> out;
  for (const auto& [seed, fl] : runs) out[seed] = get(fl);
  return out;
}
std::map<std::uint64_t, double> FinalF(const ExperimentData& e, const std::string& arm) {
  std::map<std::uint64_t, double> out;
  for (const bench::SeedRun& r : e.runs) {
    if (r.variant == arm) out[r.seed] = r.f;
  }
  return out;
}

// One table of quantities, arm a against arm b, each with its own test; Holm over the rows.
struct Row {
  std::string name;
  std::map<std::uint64_t, double> a, b;
  const char* fmt;
};
std::vector<Pairwise> PairTable(const std::string& a_name, const std::string& b_name, std::vector<Row> rows,
                                bool paired, std::ostringstream& md) {
  std::vector<Pairwise> out;
  std::vector<double> ps;
  for (const Row& r : rows) {
    out.push_back(ComparePerRun(r.a, r.b, paired));
    ps.push_back(std::isnan(out.back().p) ? 1.0 : out.back().p);
  }
  const std::vector<double> holm = stats::Holm(ps);
  md << "| quantity | " << a_name << ": median [IQR] | " << b_name << ": median [IQR] | p "
     << (paired ? "Wilcoxon" : "Mann-Whitney") << " (Holm) | A12 (" << b_name << " lower below 0.5) |\n"
     << "|---|---|---|---|---|\n";
  for (size_t k = 0; k < rows.size(); ++k) {
    auto values = [](const std::map<std::uint64_t, double>& m) {
      std::vector<double> v;
      for (const auto& [seed, x] : m) {
        if (!std::isnan(x)) v.push_back(x);
      }
      return v;
    };
    out[k].p = holm[k];
    md << "| " << rows[k].name << " | " << MedianIqr(values(rows[k].a), rows[k].fmt) << " | "
       << MedianIqr(values(rows[k].b), rows[k].fmt) << " | " << Fmt("%.2g", holm[k]) << " | " << Fmt("%.2f", out[k].a12)
       << " |\n";
  }
  md << "\n";
  return out;
}

std::vector<Row> FlightRows(const FlownRuns& a, const FlownRuns& b) {
  auto both = [&](const std::string& name, const std::function<double(const Flown&)>& get, const char* fmt) {
    return Row{name, Column(a, get), Column(b, get), fmt};
  };
  return {both("Case 1 ITAE x + y + z", [](const Flown& f) { return f.itae[0] + f.itae[1] + f.itae[2]; }, "%.4g"),
          both("Case 3 x step overshoot [%]", [](const Flown& f) { return f.overshoot[0]; }, "%.3g"),
          both("Case 3 z step settling [s]", [](const Flown& f) { return f.settling[2]; }, "%.3g"),
          both("Case 1 energy E", [](const Flown& f) { return f.energy; }, "%.4g"),
          both("Case 1 with noise: position RMS deviation [cm]", [](const Flown& f) { return 100 * f.noise_rms; }, "%.3g"),
          both("x wind pulse: recovery into 1 cm [s]", [](const Flown& f) { return f.wind_recovery[0]; }, "%.3g")};
}

// NLPID (eq. 27, 36 free gains: helical-algorithms' DGWOA runs) against a linear PID (18 gains), both
// tuned by DGWOA on Case 1 with the paper's objective at the same budget.
void PidSection(const ExperimentData& pid, const ExperimentData* nlpid, int seeds_planned, FlownCache& flights,
                std::ostringstream& md, std::ostringstream& summary) {
  const Arms arms = ArmsOf(pid);
  md << "## NLPID against linear PID" << Incomplete(arms, seeds_planned) << "\n\n"
     << "The paper's controller is the nonlinear PID of eq. 27: per term a gain that varies with the error, "
     << "K1 + K2 / (1 + exp(mu beta^2)), and a power alpha; 12 parameters a channel, of which the tuning space "
     << "`nlpid-gains` frees the 36 gains and powers. A linear PID (`pid`: K2 = 0, alpha = 1, 18 gains) is the "
     << "baseline it has to beat, and the paper does not report it. Both tuned by DGWOA on Case 1 with the paper's "
     << "objective at " << Budget(pid) << "; the NLPID runs are helical-algorithms' DGWOA runs. The two spaces "
     << "have different dimensions, so the runs are independent (Mann-Whitney), not paired by seed. Every run's "
     << "gains are flown again for the rows below the first.\n\n";
  if (!nlpid) {
    md << "(No NLPID runs in the data.)\n\n";
    return;
  }
  const std::map<std::uint64_t, Flown> empty;
  const FlownByArm& fl_pid = flights.Of(pid);
  const FlownByArm& fl_nl = flights.Of(*nlpid);
  const FlownRuns& a = fl_nl.count("dgwoa") ? fl_nl.at("dgwoa") : empty;
  const FlownRuns& b = fl_pid.count("pid") ? fl_pid.at("pid") : empty;
  std::vector<Row> rows = {{"final f (paper objective)", FinalF(*nlpid, "dgwoa"), FinalF(pid, "pid"), "%.4g"}};
  for (Row& r : FlightRows(a, b)) rows.push_back(std::move(r));
  const std::vector<Pairwise> res = PairTable("NLPID", "PID", rows, false, md);
  const bool complete = arms.fewest >= static_cast<size_t>(seeds_planned) && res[0].n_a >= static_cast<size_t>(seeds_planned);
  const Pairwise& f = res[0];
  const bool nl_better = f.p < 0.05 && f.median_a < f.median_b;
  const bool pid_better = f.p < 0.05 && f.median_b < f.median_a;
  // What the objective does not see: the flown quantities on which the linear PID is lower.
  std::string pid_lower;
  for (size_t k = 1; k < res.size(); ++k) {
    if (res[k].p < 0.05 && res[k].median_b < res[k].median_a) {
      pid_lower += (pid_lower.empty() ? "" : ", ") + rows[k].name;
    }
  }
  md << "Significantly lower with the linear PID: " << (pid_lower.empty() ? "nothing" : pid_lower) << ".\n\n";
  summary << "| The nonlinear PID of eq. 27 is the controller to tune (the paper does not compare it with a linear "
             "PID) | implied | median f NLPID "
          << Fmt("%.4g", f.median_a) << ", linear PID " << Fmt("%.4g", f.median_b) << " (p " << Fmt("%.2g", f.p)
          << ", A12 " << Fmt("%.2f", f.a12) << "), " << Budget(pid) << "; the linear PID's gains are lower on: "
          << (pid_lower.empty() ? "nothing" : pid_lower) << " | "
          << (!complete    ? "incomplete"
              : nl_better  ? "NLPID lower on the objective at equal budget"
              : pid_better ? "not supported: the linear PID ends lower at equal budget"
                           : "no benefit shown: no significant difference at equal budget")
          << " |\n";
}

// DGWOA's parts, one changed at a time from the project's default, against it.
void AblationSection(const ExperimentData& e, const std::string& plan, int seeds_planned, const fs::path& img_dir,
                     std::ostringstream& md, std::ostringstream& summary) {
  const Arms arms = ArmsOf(e);
  const bool complete = arms.fewest >= static_cast<size_t>(seeds_planned);
  md << "## DGWOA's parts on the quadcopter" << Incomplete(arms, seeds_planned) << "\n\n"
     << "DGWOA as the project runs it by default (`default`: the paper's log schedule of eq. 22 with mu = kappa "
     << "and adaptive weights of eq. 26, and the guarded contraction of the search box that replaces the paper's "
     << "literal rule, docs/optimizers.md) against the same with one part changed: GWO's linear "
     << "schedule (eq. 21), eq. 22 with each leader's mu (`leader-mu-schedule`), Table 6's fixed weights, the "
     << "paper's literal contraction rule, and no contraction. Case 1, paper objective, " << Budget(e)
     << "; runs paired by seed (the same initial population).\n\n";
  const std::vector<bench::Summary> cmp = ArmsTable(e, arms, "default", md);
  ConvergencePicture(e, plan, "DGWOA's parts, Case 1: best f, median and interquartile band", img_dir, md);
  const bench::Summary* ref = nullptr;
  for (const auto& s : cmp) {
    if (s.reference) ref = &s;
  }
  std::string helps, hurts, neutral, helps_names;
  for (const auto& s : cmp) {
    if (s.reference || !ref) continue;
    const bool sig = s.p_wilcoxon_holm < 0.05;
    if (sig && s.median > ref->median) helps_names += (helps_names.empty() ? "" : ", ") + s.variant;
    std::string& list = !sig ? neutral : s.median > ref->median ? helps : hurts;
    list += (list.empty() ? "" : ", ") + s.variant + " (" + Fmt("%.4g", s.median) + ", p " +
            Fmt("%.2g", s.p_wilcoxon_holm) + ")";
  }
  summary << "| DGWOA's parts (eq. 22's schedule, eq. 26's weights, the contraction) make it better than GWO | "
          << "each part helps | Case 1, median f of `default` " << (ref ? Fmt("%.4g", ref->median) : "-") << " at "
          << Budget(e) << "; significantly worse with the part changed: " << (helps.empty() ? "none" : helps)
          << "; significantly better: " << (hurts.empty() ? "none" : hurts)
          << "; no significant difference: " << (neutral.empty() ? "none" : neutral) << " | "
          << (!complete                          ? "incomplete"
              : hurts.empty() && neutral.empty() ? "every part helps at this budget"
              : helps.empty()                    ? "not shown: no part is needed at this budget"
                                                 : "in part: significantly worse only as " + helps_names +
                                                       "; no significant difference with the other changes")
          << " |\n";
}

// Robust tuning (several scenarios, mean of the worst two) against Case 1 alone, both flown on
// held-out scenarios neither was tuned on.
void RobustSection(const ExperimentData& e, int seeds_planned, FlownCache& flights, std::ostringstream& md,
                   std::ostringstream& summary) {
  const Arms arms = ArmsOf(e);
  const bool complete = arms.fewest >= static_cast<size_t>(seeds_planned);
  md << "## Robust against single-scenario tuning" << Incomplete(arms, seeds_planned) << "\n\n"
     << "DGWOA with the project's default objective on Case 1 alone (`single`) against "
     << "`deploy/jobs/robust-dgwoa.textproto` (`robust`: the three cases, a 20 % heavier and a 20 % lighter "
     << "vehicle, a 3 m step, and Case 2 with the paper's wind pulses and measurement noise of seed 2; f the "
     << "mean of the two worst), " << Budget(e) << ". Their tuned f measure different things; what counts is "
     << "how each tuned set flies where neither was tuned: Case 1 and Case 3 with the paper's wind pulses and "
     << "measurement noise of seed 1. Paired by seed.\n\n";
  const std::map<std::uint64_t, Flown> empty;
  const FlownByArm& fl = flights.Of(e);
  const FlownRuns& a = fl.count("single") ? fl.at("single") : empty;
  const FlownRuns& b = fl.count("robust") ? fl.at("robust") : empty;
  auto both = [&](const std::string& name, const std::function<double(const Flown&)>& get, const char* fmt) {
    return Row{name, Column(a, get), Column(b, get), fmt};
  };
  // A held-out divergence is the worst outcome: it ranks below every flight that ends (the rank
  // tests need finite values, so it counts as kDiverged).
  constexpr double kDiverged = 1e9;
  const auto worst = [](const Flown& f) {
    return f.holdout_diverged ? kDiverged : std::max(f.holdout_itae[0], f.holdout_itae[1]);
  };
  const std::vector<Pairwise> res = PairTable(
      "single", "robust",
      {both("held out, worst ITAE x + y + z", worst, "%.4g"),
       both("Case 1 + wind + noise: ITAE x + y + z", [](const Flown& f) { return f.holdout_itae[0]; }, "%.4g"),
       both("Case 3 + wind + noise: ITAE x + y + z", [](const Flown& f) { return f.holdout_itae[1]; }, "%.4g"),
       both("Case 3 + wind + noise: largest step overshoot, disturbances included [%]",
            [](const Flown& f) { return f.holdout_overshoot; },
            "%.3g")},
      true, md);
  int div_a = 0, div_b = 0;
  for (const auto& [seed, f] : a) div_a += f.holdout_diverged ? 1 : 0;
  for (const auto& [seed, f] : b) div_b += f.holdout_diverged ? 1 : 0;
  md << "Runs with a held-out divergence (their worst ITAE counted as 1e9, below any flight that ends): single " << div_a << " of " << a.size()
     << ", robust " << div_b << " of " << b.size() << ".\n\n";
  const Pairwise& w = res[0];
  summary << "| (the project's claim, not the paper's) robust tuning gives gains that hold on scenarios they were "
             "not tuned for | - | worst held-out ITAE, median single "
          << Fmt("%.4g", w.median_a) << ", robust " << Fmt("%.4g", w.median_b) << " (p " << Fmt("%.2g", w.p) << ", A12 "
          << Fmt("%.2f", w.a12) << "); held-out divergences " << div_a << " / " << div_b << "; " << Budget(e) << " | "
          << (!complete                                ? "incomplete"
              : w.p < 0.05 && w.median_b < w.median_a ? "shown at this budget"
              : w.p < 0.05                             ? "not shown: single-scenario tuning holds better"
                                                       : "not shown: no significant difference")
          << " |\n";
}

// DGWOA's parts on the benchmark functions: median per variant and function, the best in bold, and
// per variant the functions on which it is significantly better or worse than the paper's reading.
void BenchmarkAblationSection(const ExperimentData& e, int seeds_planned, std::ostringstream& md,
                              std::ostringstream& summary) {
  const Arms arms = ArmsOf(e);
  const std::vector<bench::Summary> cmp = bench::Compare(e.runs, INFINITY, "default");
  std::vector<std::string> problems;
  std::map<std::pair<std::string, std::string>, const bench::Summary*> at;
  for (const bench::Summary& s : cmp) {
    if (std::find(problems.begin(), problems.end(), s.problem) == problems.end()) problems.push_back(s.problem);
    at[{s.problem, s.variant}] = &s;
  }
  size_t fewest = SIZE_MAX;
  for (const auto& s : cmp) fewest = std::min(fewest, static_cast<size_t>(s.runs));
  const bool complete = !cmp.empty() && fewest >= static_cast<size_t>(seeds_planned);
  md << "## DGWOA's parts on the benchmark functions" << (complete ? "" : " (incomplete)") << "\n\n"
     << "The same variants as on the quadcopter, on F1-F13 origin-centred and shifted and rotated (30 agents, 500 "
     << "iterations, " << (fewest == SIZE_MAX ? 0 : fewest) << " seeds): median final f, the best of each row in "
     << "bold; a variant's cell is marked + where it is significantly better than `default` (Wilcoxon paired by seed, "
     << "Holm over the variants of the function) and - where significantly worse.\n\n| function |";
  for (const auto& v : arms.names) md << " " << v << " |";
  md << "\n|---|";
  for (size_t k = 0; k < arms.names.size(); ++k) md << "---|";
  md << "\n";
  std::map<std::string, std::array<int, 2>> tally;  // variant -> {better, worse}
  for (const auto& p : problems) {
    double best = INFINITY;
    for (const auto& v : arms.names) {
      if (at.count({p, v})) best = std::min(best, at[{p, v}]->median);
    }
    md << "| " << p << " |";
    for (const auto& v : arms.names) {
      if (!at.count({p, v})) {
        md << " - |";
        continue;
      }
      const bench::Summary& s = *at[{p, v}];
      const double ref = at.count({p, "default"}) ? at[{p, "default"}]->median : NAN;
      std::string mark;
      if (!s.reference && s.p_wilcoxon_holm < 0.05) {
        mark = s.median < ref ? " +" : s.median > ref ? " -" : "";
        if (mark == " +") ++tally[v][0];
        if (mark == " -") ++tally[v][1];
      }
      const std::string cell = Fmt("%.3g", s.median) + mark;
      md << " " << (s.median == best ? "**" + cell + "**" : cell) << " |";
    }
    md << "\n";
  }
  // A variant whose every run ends where the default's does: the part never acted here.
  std::map<std::tuple<std::string, std::string, std::uint64_t>, double> f_of;
  for (const bench::SeedRun& r : e.runs) f_of[{r.problem, r.variant, r.seed}] = r.f;
  std::string identical;
  for (const auto& v : arms.names) {
    if (v == "default") continue;
    bool same = true;
    for (const bench::SeedRun& r : e.runs) {
      if (r.variant != v) continue;
      const auto it = f_of.find({r.problem, "default", r.seed});
      same = same && it != f_of.end() && it->second == r.f;
    }
    if (same) identical += (identical.empty() ? "" : ", ") + v;
  }
  std::string counts;
  for (const auto& v : arms.names) {
    if (v == "default") continue;
    counts += (counts.empty() ? "" : "; ") + v + " better on " + std::to_string(tally[v][0]) + ", worse on " +
              std::to_string(tally[v][1]);
  }
  md << "\nAgainst `default`, of " << problems.size() << " functions: " << counts << ".";
  if (!identical.empty()) {
    md << " Every run of " << identical << " ends where the default's does, to the last bit: the search box "
       << "contracts only on generations with infeasible candidates, and the benchmark functions have none.";
  }
  md << "\n\n";
  int better_total = 0, worse_total = 0;
  for (const auto& [v, t] : tally) {
    better_total += t[0];
    worse_total += t[1];
  }
  summary << "| DGWOA's parts on the benchmark functions | each part helps | against the default, of "
          << problems.size() << " functions: " << counts
          << (identical.empty() ? "" : " (" + identical + ": identical runs, the part never acts here)") << " | "
          << (!complete                          ? "incomplete"
              : better_total == 0 && worse_total > 0 ? "every changed part does worse"
              : better_total > 0 && worse_total > 0  ? "mixed: each change helps on some functions and hurts on others"
              : better_total > 0                     ? "not shown: changing a part only helps"
                                                     : "no part makes a difference here")
          << " |\n";
}

// How the job of `arm` treats x's and y's integral gains, from its kept job (the preset when none
// was kept: every gain free).
std::string PositionLoops(const ExperimentData& e, const std::string& arm) {
  const auto it = e.space.find(arm);
  if (it == e.space.end()) return "x's and y's integral gains free";
  for (const char* name : {"x.K31", "x.K32", "y.K31", "y.K32"}) {
    const quadsim::ParamSpec& p = it->second.Spec(quadsim::ParamIndex(name));
    if (!p.fixed || p.value != 0) return "x's and y's integral gains free";
  }
  return "PD position loops: x's and y's integral gains fixed at 0";
}
int FreeGains(const ExperimentData& e, const std::string& arm) {
  const auto it = e.space.find(arm);
  return it == e.space.end() ? quadsim::TuningSpace::Preset("nlpid-gains").NumFree() : it->second.NumFree();
}

// The project's default (engineering) objective against the paper's, both DGWOA at Table 6's
// budget on Case 1: what an engineer checks before flying the tuned set, run by run.
void EngineeringSection(const ExperimentData& eng, const ExperimentData* paper, int seeds_planned, FlownCache& flights,
                        std::ostringstream& md, std::ostringstream& summary) {
  const Arms arms = ArmsOf(eng);
  const bool complete = arms.fewest >= static_cast<size_t>(seeds_planned);
  auto feedforward = [](const ExperimentData* e, const std::string& arm) {
    if (!e) return std::string("-");
    const auto it = e->controller.find(arm);
    return std::string(quadsim::FeedforwardName(it == e->controller.end() ? quadsim::Feedforward::kReference
                                                                          : it->second.feedforward));
  };
  md << "## The default objective against the paper's" << Incomplete(arms, seeds_planned) << "\n\n"
     << "`deploy/jobs/helical-dgwoa.textproto` as shipped (Case 1 with the project's default objective: hover "
     << "stable with a margin of 0.02 1/s, damping ratio at least 0.1, step overshoot at most 10 %, with Case 3 "
     << "and a 3 m step as guards of weight 0; the controller's feed-forward `" << feedforward(&eng, "dgwoa")
     << "`; " << PositionLoops(eng, "dgwoa")
     << "; docs/model.md), against the same job with the paper's objective (`paper-model`, "
     << "`tests/bench/jobs/helical-dgwoa-paper-model.textproto`: only divergence is a constraint), and against "
     << "Case 1 alone with the paper's objective and eq. 31's feed-forward (`" << feedforward(paper, "dgwoa")
     << "`; helical-algorithms' DGWOA runs), all DGWOA at " << Budget(eng) << ". Every run's gains are flown "
     << "again, under the controller options of the job they were tuned with, and checked; each ITAE bar is 1.2 "
     << "times the median ITAE of the paper objective's runs it names.\n\n";
  const FlownRuns empty;
  const FlownByArm& fe = flights.Of(eng);
  const FlownRuns& e = fe.count("dgwoa") ? fe.at("dgwoa") : empty;
  const FlownRuns& pm = fe.count("paper-model") ? fe.at("paper-model") : empty;
  const FlownRuns* pp = nullptr;
  if (paper) {
    const FlownByArm& fp = flights.Of(*paper);
    if (fp.count("dgwoa")) pp = &fp.at("dgwoa");
  }
  const FlownRuns& p = pp ? *pp : empty;
  auto itae_bar = [](const FlownRuns& runs) {
    std::vector<double> v;
    for (const auto& [seed, f] : runs) v.push_back(f.itae[0] + f.itae[1] + f.itae[2]);
    return v.empty() ? NAN : 1.2 * stats::Median(v);
  };
  const double bar_same = itae_bar(pm), bar_paper = itae_bar(p);
  struct Check {
    std::string name;
    std::function<bool(const Flown&)> holds;
    std::function<double(const Flown&)> value;
    const char* fmt;
  };
  const auto itae_sum = [](const Flown& f) { return f.itae[0] + f.itae[1] + f.itae[2]; };
  const std::vector<Check> checks = {
      {"closed loop at hover: spectral abscissa < -0.02 1/s", [](const Flown& f) { return f.hover_abscissa < -0.02; },
       [](const Flown& f) { return f.hover_abscissa; }, "%.3g"},
      {"least damping ratio at hover >= 0.1", [](const Flown& f) { return f.hover_damping >= 0.1; },
       [](const Flown& f) { return f.hover_damping; }, "%.3g"},
      {"Case 1's x step overshoots at most 10 % [%]", [](const Flown& f) { return f.case1_x_overshoot <= 10; },
       [](const Flown& f) { return f.case1_x_overshoot; }, "%.3g"},
      {"Case 3 with wind and noise: no divergence; largest step overshoot, disturbances included [%]",
       [](const Flown& f) { return !std::isnan(f.holdout_itae[1]); }, [](const Flown& f) { return f.holdout_overshoot; },
       "%.3g"},
      {"Case 1 with wind and noise: no divergence, ITAE x + y + z", [](const Flown& f) { return !std::isnan(f.holdout_itae[0]); },
       [](const Flown& f) { return f.holdout_itae[0]; }, "%.4g"},
      {"3 m step: no divergence, largest overshoot [%]", [](const Flown& f) { return f.step3m_ok; },
       [](const Flown& f) { return f.step3m_overshoot; }, "%.3g"},
      {"Case 1 ITAE x + y + z within 1.2x of the paper objective's median on the same job (" + Fmt("%.4g", bar_same) + ")",
       [bar_same, itae_sum](const Flown& f) { return itae_sum(f) <= bar_same; }, itae_sum, "%.4g"},
      {"Case 1 ITAE x + y + z within 1.2x of the paper objective's median with eq. 31's feed-forward (" +
           Fmt("%.4g", bar_paper) + ")",
       [bar_paper, itae_sum](const Flown& f) { return itae_sum(f) <= bar_paper; }, itae_sum, "%.4g"},
  };
  const size_t n_itae_bars = 2;
  md << "| check | default objective: runs that pass | median [IQR] | paper objective, same job: runs that pass | "
        "median [IQR] | paper objective, eq. 31's feed-forward: runs that pass | median [IQR] |\n"
     << "|---|---|---|---|---|---|---|\n";
  auto tally = [](const FlownRuns& runs, const Check& c, std::vector<double>* values) {
    int n = 0;
    for (const auto& [seed, f] : runs) {
      n += c.holds(f) ? 1 : 0;
      if (!std::isnan(c.value(f))) values->push_back(c.value(f));
    }
    return n;
  };
  int all_pass = 0;
  for (const auto& [seed, f] : e) {
    bool ok = true;
    for (size_t k = 0; k + n_itae_bars < checks.size(); ++k) ok = ok && checks[k].holds(f);
    all_pass += ok ? 1 : 0;
  }
  std::vector<int> passes;
  for (const Check& c : checks) {
    md << "| " << c.name;
    for (const FlownRuns* runs : {&e, &pm, &p}) {
      std::vector<double> v;
      const int n = tally(*runs, c, &v);
      if (runs == &e) passes.push_back(n);
      md << " | " << n << " of " << runs->size() << " | " << MedianIqr(v, c.fmt);
    }
    md << " |\n";
  }
  const int n = static_cast<int>(e.size());
  const int within_same = passes[checks.size() - 2], within_paper = passes[checks.size() - 1];
  // The bar on the typical run: the default objective's median ITAE over the paper objective's.
  const double ratio_same = itae_bar(e) / bar_same, ratio_paper = itae_bar(e) / bar_paper;
  md << "\nEvery check but the ITAE bars: " << all_pass << " of " << n << " runs of the default objective. "
     << "Median ITAE of the default objective over the paper objective's: " << Fmt("%.3g", ratio_same)
     << " on the same job, " << Fmt("%.3g", ratio_paper) << " against eq. 31's feed-forward.\n\n";
  // The example job's PD position loops against the same two jobs with x's and y's integral gains
  // free (the preset's 36 gains): the evidence for fixing them (docs/model.md, "Position integrals").
  const FlownRuns& ei = fe.count("xy-integrals") ? fe.at("xy-integrals") : empty;
  const FlownRuns& pi = fe.count("paper-model-xy-integrals") ? fe.at("paper-model-xy-integrals") : empty;
  if (!ei.empty() && !pi.empty()) {
    md << "### Position integrals: free against off\n\n"
       << "The same two jobs with x's and y's integral gains free (`xy-integrals` and `paper-model-xy-integrals`: "
       << FreeGains(eng, "xy-integrals") << " free gains; `tests/bench/jobs/helical-dgwoa-xy-integrals.textproto` and "
       << "`helical-dgwoa-paper-model-xy-integrals.textproto`) against the example job's ("
       << PositionLoops(eng, "dgwoa") << ", " << FreeGains(eng, "dgwoa")
       << " free gains), same seeds and budget, paired by seed.\n\n";
    PairTable("integrals free", "integrals off",
              {Row{"default objective: Case 1 ITAE x + y + z", Column(ei, itae_sum), Column(e, itae_sum), "%.4g"},
               Row{"paper objective: Case 1 ITAE x + y + z", Column(pi, itae_sum), Column(pm, itae_sum), "%.4g"}},
              true, md);
    // itae_bar is 1.2 medians: the ratio of two is the ratio of the medians.
    md << "Median ITAE of the default objective with the integrals off over the paper objective's with them free: "
       << Fmt("%.3g", itae_bar(e) / itae_bar(pi)) << ".\n\n";
  }
  summary << "| (the project's default objective, not the paper's) the tuned set is one an engineer can fly: stable at "
             "hover with margin, Case 1's x step within 10 %, no divergence on Case 3 with wind and noise or on a 3 m "
             "step, and an ITAE sum within 1.2x of the paper objective's on the same job | - | every check but the "
             "ITAE bars in "
          << all_pass << " of " << n << " runs; median ITAE " << Fmt("%.3g", ratio_same)
          << " x the paper objective's on the same job (each run within 1.2 x of its median in " << within_same << " of "
          << n << "), " << Fmt("%.3g", ratio_paper) << " x that of the paper objective with eq. 31's feed-forward (within "
          << "1.2 x in " << within_paper << " of " << n << "); " << Budget(eng) << " | "
          << (!complete ? "incomplete"
              : all_pass == n && within_same == n ? "holds in every run"
              : all_pass == n && ratio_same <= 1.2 ? "the checks hold in every run, the ITAE bar on the median run"
              : all_pass == n ? "the checks hold in every run; the ITAE bar does not"
                              : "not in every run (see the section)")
          << " |\n";
}

// One row per run of the plan: what it was, its final result, and what the report measured when it
// flew the run's gains (blank for the benchmark functions).
void WriteRunsCsv(const std::vector<ExperimentData>& experiments, FlownCache& cache, const std::string& path) {
  std::ostringstream csv;
  const char* kRow[6] = {"x", "y", "z", "phi", "theta", "psi"};
  csv << "experiment,arm,algorithm,problem,seed,population,generations,evaluations,f,feasible,wall_s,"
         "evaluations_to_target,itae_x,itae_y,itae_z,energy,saturation";
  for (const char* what : {"rise_s", "settling_s", "overshoot_pct"}) {
    for (const char* r : kRow) csv << ',' << what << '_' << r;
  }
  csv << ",wind_peak_x_m,wind_recovery_x_s,wind_peak_y_m,wind_recovery_y_s,noise_rms_m,noise_energy,"
         "holdout_helical_itae,holdout_square_itae,holdout_square_overshoot_pct,holdout_diverged,"
         "case1_x_overshoot_pct,hover_spectral_abscissa,hover_min_damping,step3m_ok,step3m_overshoot_pct\n";
  auto num = [](double v) { return std::isnan(v) ? std::string() : Fmt("%.10g", v); };
  for (const ExperimentData& e : experiments) {
    const bool quad = !e.runs.empty() && e.runs.front().problem == "quad";
    if (quad) cache.Of(e);
    for (const bench::SeedRun& r : e.runs) {
      const std::string problem =
          !quad ? r.problem
          : e.name.rfind("circular", 0) == 0 ? "circular"
          : e.name.rfind("square", 0) == 0   ? "square"
          : r.variant == "robust"            ? "robust-dgwoa scenarios"
                                             : "helical";
      csv << e.name << ',' << r.variant << ',' << r.algorithm << ',' << problem << ',' << r.seed << ','
          << (r.generations > 0 ? r.evaluations / static_cast<std::uint64_t>(r.generations) : 0) << ','
          << r.generations << ',' << r.evaluations << ',' << num(r.f) << ',' << (r.feasible ? 1 : 0) << ','
          << num(r.wall_s) << ',' << r.evaluations_to_target;
      const Flown* f = quad ? cache.Find(e.name, r.variant, r.seed) : nullptr;
      if (!f) {
        csv << std::string(5 + 18 + 10 + 5, ',') << '\n';
        continue;
      }
      csv << ',' << num(f->itae[0]) << ',' << num(f->itae[1]) << ',' << num(f->itae[2]) << ',' << num(f->energy)
          << ',' << num(f->saturation);
      for (const auto* v : {&f->rise, &f->settling, &f->overshoot}) {
        for (double x : *v) csv << ',' << num(x);
      }
      csv << ',' << num(f->wind_peak[0]) << ',' << num(f->wind_recovery[0]) << ',' << num(f->wind_peak[1]) << ','
          << num(f->wind_recovery[1]) << ',' << num(f->noise_rms) << ',' << num(f->noise_energy) << ','
          << num(f->holdout_itae[0]) << ',' << num(f->holdout_itae[1]) << ',' << num(f->holdout_overshoot) << ','
          << f->holdout_diverged << ',' << num(f->case1_x_overshoot) << ',' << num(f->hover_abscissa) << ','
          << num(f->hover_damping) << ',' << (f->step3m_ok ? 1 : 0) << ',' << num(f->step3m_overshoot) << '\n';
    }
  }
  WriteTextFile(path, csv.str());
}

}  // namespace

double ImprovementPercent(double reference, double ours) { return 100.0 * (reference - ours) / reference; }

int GenerationsToWithin(const std::vector<double>& curve, double reference, double fraction) {
  const double bar = reference >= 0 ? reference * (1 + fraction) : reference * (1 - fraction);
  for (size_t g = 0; g < curve.size(); ++g) {
    if (curve[g] <= bar) return static_cast<int>(g) + 1;
  }
  return 0;
}

std::vector<ExperimentData> ReadExperiments(const std::string& data_dir) {
  if (!fs::is_directory(data_dir)) throw std::invalid_argument("no data in '" + data_dir + "' (run the plan first)");
  std::vector<fs::path> dirs;
  for (const auto& d : fs::directory_iterator(data_dir)) {
    if (d.is_directory()) dirs.push_back(d.path());
  }
  std::sort(dirs.begin(), dirs.end());
  std::vector<ExperimentData> out;
  for (const fs::path& dir : dirs) {
    std::vector<fs::path> files;
    for (const auto& f : fs::directory_iterator(dir)) files.push_back(f.path());
    std::sort(files.begin(), files.end());
    ExperimentData e;
    e.name = dir.filename().string();
    std::string curves;
    bool header = false;
    for (const fs::path& f : files) {
      const std::string name = f.filename().string();
      const auto ends = [&](const std::string& s) {
        return name.size() >= s.size() && name.compare(name.size() - s.size(), s.size(), s) == 0;
      };
      if (ends(".curves.csv")) {
        // One file per run: keep the first header only.
        std::string text = Read(f);
        const size_t nl = text.find('\n');
        if (header && nl != std::string::npos) text = text.substr(nl + 1);
        header = true;
        curves += text;
      } else if (ends(".csv")) {
        for (bench::SeedRun& r : bench::ReadPerSeedCsv(Read(f), f.string())) e.runs.push_back(std::move(r));
      } else if (ends(".job.textproto")) {
        // The job an arm was tuned with (reproduce.sh keeps a copy): its gains are flown under its
        // controller options.
        const tuning::TuningJob job = jobspec::ToTuningJob(jobspec::ParseJobText(Read(f), f.string()));
        const std::string arm = name.substr(0, name.size() - std::string(".job.textproto").size());
        e.controller[arm] = job.scenarios.at(0).controller;
        e.space[arm] = job.space;
      } else if (ends(".params")) {
        const size_t at = name.rfind("-seed");
        if (at == std::string::npos) throw std::invalid_argument(f.string() + ": not named ALGORITHM-seedNN.params");
        const std::uint64_t seed = std::stoull(name.substr(at + 5));
        const std::string text = Read(f);
        // The first line names the tuning space the values belong to ("# tuning space pid, ...").
        std::string space = "nlpid-gains";
        const std::string tag = "# tuning space ";
        if (text.compare(0, tag.size(), tag) == 0) {
          const size_t end = text.find_first_of(", \n", tag.size());
          space = text.substr(tag.size(), end == std::string::npos ? std::string::npos : end - tag.size());
        }
        std::istringstream in(text);
        std::vector<double> v;
        for (std::string line; std::getline(in, line);) {
          std::istringstream ls(line.substr(0, line.find('#')));
          for (double x; ls >> x;) v.push_back(x);
        }
        e.params[{name.substr(0, at), seed}] =
            quadsim::ParseParameterVector(quadsim::TuningSpace::Preset(space), v);
      }
    }
    if (!curves.empty()) e.curves = ReadCurvesCsv(curves, dir.string());
    if (!e.runs.empty()) out.push_back(std::move(e));
  }
  return out;
}

void WriteReproductionReport(const std::vector<ExperimentData>& experiments, const std::string& plan,
                             int seeds_planned, const std::string& data_dir_shown, const std::string& out_path,
                             const std::string& runs_csv_path) {
  const fs::path out(out_path);
  const fs::path img_dir = out.parent_path() / "img";
  fs::create_directories(img_dir);
  std::ostringstream md, summary;
  double compute_s = 0;
  size_t total_runs = 0;

  // Links to the other docs, from wherever the report is written under docs/.
  std::string docs = "";
  {
    const fs::path abs = fs::absolute(out).parent_path();
    for (fs::path p = abs; !p.empty() && p != p.root_path(); p = p.parent_path()) {
      if (p.filename() == "docs") {
        docs = fs::relative(p, abs).string();
        docs = docs == "." ? "" : docs + "/";
        break;
      }
    }
  }
  const RiseTimeBound bound = StepRiseBound(quadsim::PlantParams{});

  md << "## The headline percentages\n\n"
     << "The abstract says that \"(z, y, x) has been improved with (92.87, 96.95, and 99.69) percentage\". "
     << "Those are the reductions of the **rise time** of DGWOA's steps against the reference method [4] in "
     << "Table 3, 100 (t_ref - t_DGWOA) / t_ref, computed here from the table:\n\n"
     << "| axis | Table 3, DGWOA | Table 3, reference [4] | reduction | abstract |\n|---|---|---|---|---|\n";
  bool headline_matches = true;
  for (const PaperRise& r : kPaperRise) {
    const double pct = ImprovementPercent(r.reference_s, r.dgwoa_s);
    headline_matches = headline_matches && std::abs(pct - r.abstract_percent) < 0.01;
    md << "| " << r.axis << " | " << Fmt("%.4g", r.dgwoa_s * 1e3) << " ms | " << Fmt("%.4g", r.reference_s) << " s | "
       << Fmt("%.2f", pct) << " % | " << Fmt("%.2f", r.abstract_percent) << " % |\n";
  }
  md << "\nNo controller of this plant can show such a rise time. Its four rotors give at most T_max = 4 b "
     << "Omega_max^2, so a horizontal acceleration is at most T_max / m = " << Fmt("%.2f", bound.horizontal_accel)
     << " m/s^2 at any tilt, and a vertical one at most T_max / m - g = " << Fmt("%.2f", bound.vertical_accel)
     << " m/s^2. From rest, a vehicle whose acceleration is bounded by a reaches 10 % and 90 % of a 1 m step at "
     << "the earliest at sqrt(0.2/a) and sqrt(1.8/a), so its 10-90 % rise time is at least:\n\n"
     << "| axis | bound from the model | Table 3, DGWOA | ratio |\n|---|---|---|---|\n";
  for (const PaperRise& r : kPaperRise) {
    const double b = std::string(r.axis) == "z" ? bound.vertical_rise_s : bound.horizontal_rise_s;
    md << "| " << r.axis << " | " << Fmt("%.3f", b) << " s | " << Fmt("%.4g", r.dgwoa_s * 1e3) << " ms | "
       << Fmt("%.0f", b / r.dgwoa_s) << "x |\n";
  }
  md << "\n(Drag and the attitude loop's lag only make a rise slower. `report::StepRiseBound` computes the bound "
     << "from the plant's parameters, and a test flies random gain sets and the tuned ones through the square "
     << "case's steps and checks that no measured rise is faster.) The percentages therefore compare rise times "
     << "that this plant cannot have, and say nothing about tracking error.\n\n";
  summary << "| the abstract's \"(z, y, x) improved by 92.87, 96.95, 99.69 %\" | rise-time reductions against [4] | "
          << (headline_matches ? "the same three numbers, computed from Table 3's rise times" : "Table 3 does not give them")
          << "; the rise times they come from (3.6-48 ms) are "
          << Fmt("%.0f", bound.horizontal_rise_s / kPaperRise[2].dgwoa_s) << "x (x) and "
          << Fmt("%.0f", bound.vertical_rise_s / kPaperRise[0].dgwoa_s) << "x (z) below what this plant allows | "
          << "explained; not reproducible on this plant |\n";

  FlownCache cache;
  // The sections in the order of the argument: the paper's main experiment, its other cases, then
  // what the paper assumes without measuring it, then the benchmark functions.
  const std::vector<std::string> order = {"helical-algorithms", "circular-algorithms", "square-algorithms",
                                          "helical-pid",        "helical-ablations",   "helical-engineering",
                                          "robust-vs-single",   "benchmarks-shifted-rotated",
                                          "benchmarks-ablations"};
  auto rank = [&](const ExperimentData* e) {
    const auto it = std::find(order.begin(), order.end(), e->name);
    return it == order.end() ? order.size() : static_cast<size_t>(it - order.begin());
  };
  std::vector<const ExperimentData*> sorted;
  const ExperimentData* helical = nullptr;
  for (const ExperimentData& e : experiments) {
    sorted.push_back(&e);
    if (e.name == "helical-algorithms") helical = &e;
  }
  std::stable_sort(sorted.begin(), sorted.end(),
                   [&](const ExperimentData* a, const ExperimentData* b) { return rank(a) < rank(b); });
  for (const ExperimentData* ep : sorted) {
    const ExperimentData& e = *ep;
    if (e.name == "helical-pid" || e.name == "helical-ablations" || e.name == "robust-vs-single" ||
        e.name == "helical-engineering" ||
        e.name == "circular-algorithms" || e.name == "square-algorithms" || e.name == "benchmarks-ablations") {
      for (const bench::SeedRun& r : e.runs) compute_s += r.wall_s;
      total_runs += e.runs.size();
    }
    if (e.name == "helical-pid") {
      PidSection(e, helical, seeds_planned, cache, md, summary);
      continue;
    }
    if (e.name == "helical-engineering") {
      EngineeringSection(e, helical, seeds_planned, cache, md, summary);
      continue;
    }
    if (e.name == "helical-ablations") {
      AblationSection(e, plan, seeds_planned, img_dir, md, summary);
      continue;
    }
    if (e.name == "robust-vs-single") {
      RobustSection(e, seeds_planned, cache, md, summary);
      continue;
    }
    if (e.name == "circular-algorithms" || e.name == "square-algorithms") {
      OtherCaseSection(e, e.name == "circular-algorithms" ? "Case 2 (circular)" : "Case 3 (square)", plan,
                       seeds_planned, img_dir, cache, md, summary);
      continue;
    }
    if (e.name == "benchmarks-ablations") {
      BenchmarkAblationSection(e, seeds_planned, md, summary);
      continue;
    }
    if (!e.runs.empty() && e.runs.front().problem != "quad") {
      compute_s += BenchmarkSection(e, seeds_planned, md, summary);
      total_runs += e.runs.size();
      continue;
    }
    std::map<std::string, std::vector<const bench::SeedRun*>> by_alg;
    std::vector<std::string> algs;
    for (const bench::SeedRun& r : e.runs) {
      if (!by_alg.count(r.algorithm)) algs.push_back(r.algorithm);
      by_alg[r.algorithm].push_back(&r);
      compute_s += r.wall_s;
      ++total_runs;
    }
    size_t fewest = SIZE_MAX;
    for (const auto& a : algs) fewest = std::min(fewest, by_alg[a].size());
    const bool complete = fewest >= static_cast<size_t>(seeds_planned);
    const std::string status = complete ? "" : " (incomplete: " + std::to_string(fewest) + " of " +
                                                   std::to_string(seeds_planned) + " runs of some algorithm so far)";
    int population = 0, generations = 0;
    if (!e.runs.empty()) {
      generations = e.runs.front().generations;
      population = generations > 0 ? static_cast<int>(e.runs.front().evaluations / generations) : 0;
    }
    // The best f any run reached: the common reference of "within x %".
    double best_any = INFINITY;
    for (const bench::SeedRun& r : e.runs) best_any = std::min(best_any, r.f);

    const std::string what = e.name == "helical-algorithms" ? "Case 1 with the paper's objective (ITAE, eq. 29)"
                                                             : "Experiment " + e.name;
    md << "## " << e.name << status << "\n\n"
       << what << ", population " << population << ", " << generations
       << " generations (" << e.runs.front().evaluations << " evaluations per run), the same initial population "
       << "for every algorithm of a seed. Final f per algorithm: median [interquartile range], and the "
       << "comparison with DGWOA by Wilcoxon's signed-rank test on the runs paired by seed and by "
       << "Mann-Whitney's U, both Holm-corrected, with Vargha and Delaney's A12 (below 0.5: the algorithm "
       << "tends to end lower than DGWOA).\n\n";
    const std::vector<bench::Summary> cmp = ArmsTable(e, ArmsOf(e), "dgwoa", md);
    const bench::Summary* dg = nullptr;
    bool dg_best = true, other_better = false;
    for (const bench::Summary& s : cmp) {
      if (s.reference) dg = &s;
    }
    for (const bench::Summary& s : cmp) {
      if (s.reference || !dg) continue;
      const bool significant = s.p_wilcoxon_holm < 0.05;
      if (!(dg->median < s.median && significant)) dg_best = false;
      if (s.median < dg->median && significant) other_better = true;
    }

    // Section V's mean, standard deviation and computation time, beside ours.
    {
      md << "**Mean, standard deviation and time** (section V gives them per algorithm, for an objective and a "
         << "budget it does not state):\n\n| algorithm | paper: mean / std / time | here: mean / std of the final f | "
            "here: median wall time per run | here: per evaluation |\n|---|---|---|---|---|\n";
      std::string order_paper, order_here;
      for (const bench::Summary& s : cmp) {
        std::vector<double> walls;
        for (const auto* r : by_alg[s.algorithm]) walls.push_back(r->wall_s);
        const double evals = static_cast<double>(by_alg[s.algorithm].front()->evaluations);
        for (const auto& row : kPaperObjective) {
          if (s.algorithm != row.algorithm) continue;
          md << "| " << Upper(s.algorithm) << " | " << Fmt("%.4g", row.mean) << " / " << Fmt("%.3g", row.std) << " / "
             << Fmt("%.4g s", row.seconds) << " | " << Fmt("%.4g", s.mean) << " / " << Fmt("%.3g", s.std) << " | "
             << Fmt("%.1f s", stats::Median(walls)) << " | " << Fmt("%.2f ms", 1e3 * stats::Median(walls) / evals)
             << " |\n";
        }
      }
      const double evals = static_cast<double>(e.runs.front().evaluations);
      md << "\nAt Table 6's budget a run is " << Fmt("%.0f", evals) << " evaluations, each a closed-loop flight of "
         << "100 s; the paper's 0.1456 s for DGWOA would be " << Fmt("%.1f us", 1e6 * 0.1456 / evals)
         << " per flight: " << Fmt("%.2f ns", 1e9 * 0.1456 / evals / 1e5) << " per step of the 10^5 RK4 steps of a "
         << "100-s flight at 1 ms, less than one clock cycle of any processor. Its times, and "
         << "its means (2.7-4.7, far below the ITAE sums of Table 4), belong to a run this page cannot identify.\n\n";
      std::vector<double> walls_all;
      summary << "| Section V: mean / std of the objective 2.74 / 0.080 (DGWOA), 3.81 / 0.081 (GWO), 4.65 / 0.073 (PSO); "
              << "time 0.146 s (DGWOA), 0.173 s (GWO), 1.65 s (PSO) | DGWOA lowest mean, and fastest | mean / std ";
      for (const bench::Summary& s : cmp) {
        summary << Upper(s.algorithm) << " " << Fmt("%.4g", s.mean) << " / " << Fmt("%.3g", s.std) << ", ";
      }
      summary << "at " << Fmt("%.0f", evals) << " evaluations per run; a run's time is its " << Fmt("%.0f", evals)
              << " flights (the algorithms' own arithmetic is well under 1 % of it), so it measures the machine's load "
              << "when the run was made, not the algorithm | "
              << (complete ? "the times cannot be for this budget; see the section" : "incomplete")
              << " |\n";
    }

    // Convergence: three definitions, since the paper gives none.
    md << "**Convergence** (Fig. 4: the paper has DGWOA converge at iteration 7, GWO at 15 and PSO at 30, and "
       << "defines neither the criterion nor the measure). Per run, three measures:\n\n"
       << "- *flat*: the generation from which the run's best f stays within 1 % (or 10 %, or a factor 2) of its "
       << "own final value (the curve looks flat from there on, at the scale of a plot: what a convergence figure "
       << "on a log axis shows);\n"
       << "- *near the best*: the generation at which its best f comes within 5 % of the best f any run of any "
       << "algorithm reached here (" << Fmt("%.4g", best_any) << "), 0 when never;\n"
       << "- *target*: the evaluations to reach f <= " << Fmt("%.4g", kTarget) << " (" << Fmt("%.2f", kTarget / best_any)
       << " times that best), a fixed bar for every algorithm.\n\n"
       << "| algorithm | paper's iteration | flat (1 %): median [IQR] | flat (10 %) | flat (2x) | near the best: runs "
          "reaching | near the best: median generation | target: runs reaching | target: median evaluations |\n"
          "|---|---|---|---|---|---|---|---|---|\n";
    std::map<std::string, double> flat_median, knee_median;
    for (const std::string& a : algs) {
      const AlgorithmCurves* c = CurvesOf(e, a);
      std::vector<double> flat, flat10, flat2x, near, evals;
      if (c) {
        for (const auto& run : c->runs) {
          if (run.empty()) continue;
          flat.push_back(GenerationsToWithin(run, run.back(), 0.01));
          flat10.push_back(GenerationsToWithin(run, run.back(), 0.10));
          flat2x.push_back(GenerationsToWithin(run, run.back(), 1.0));
          const int g = GenerationsToWithin(run, best_any, 0.05);
          if (g > 0) near.push_back(g);
          const int t = GenerationsToWithin(run, kTarget, 0.0);
          if (t > 0) evals.push_back(static_cast<double>(t) * population);
        }
      }
      int paper = 0;
      for (const auto& p : kPaperConvergence) {
        if (a == p.algorithm) paper = p.iteration;
      }
      flat_median[a] = flat.empty() ? NAN : stats::Median(flat);
      knee_median[a] = flat2x.empty() ? NAN : stats::Median(flat2x);
      md << "| " << Upper(a) << " | " << (paper ? std::to_string(paper) : "-") << " | " << MedianIqr(flat, "%.0f") << " | "
         << MedianIqr(flat10, "%.0f") << " | " << MedianIqr(flat2x, "%.0f") << " | "
         << near.size() << " of " << by_alg[a].size() << " | " << (near.empty() ? "-" : Fmt("%.0f", stats::Median(near)))
         << " | " << evals.size() << " of " << by_alg[a].size() << " | "
         << (evals.empty() ? "-" : Fmt("%.0f", stats::Median(evals))) << " |\n";
    }
    const std::string svg_name = "repro-" + plan + "-" + e.name + "-convergence.svg";
    WriteTextFile((img_dir / svg_name).string(),
                  ConvergenceBandsSvg(e.curves, "Case 1, paper objective: best f, median and interquartile band",
                                      "generation"));
    md << "\n![convergence: median and interquartile band of the best f per generation](img/"
       << svg_name.substr(0, svg_name.size() - 4) << ".png)\n\n"
       << "(SVG: [img/" << svg_name << "](img/" << svg_name << "))\n\n";

    // Tables 3 and 4, Figs. 8 and 9: every run's tuned gains flown again (see Fly).
    FlownByArm flown = cache.Of(e);
    const char* kAxis[3] = {"x", "y", "z"};
    std::string table4_verdict, table3_attitude;
    if (!flown.empty()) {
      md << "**Table 4: ITAE per axis.** Every run's tuned gains flown again on Case 1; median [IQR] over the runs, "
         << "and Wilcoxon's test of each algorithm against DGWOA paired by seed (Holm over the six comparisons).\n\n"
         << "| axis | paper: DGWOA / GWO / PSO | paper: [4] |";
      for (const auto& a : algs) md << " " << Upper(a) << " |";
      md << " p GWO vs DGWOA | p PSO vs DGWOA |\n|---|---|---|";
      for (size_t k = 0; k < algs.size(); ++k) md << "---|";
      md << "---|---|\n";
      std::vector<double> ps;
      std::vector<std::array<double, 2>> axis_p(3, {NAN, NAN});
      std::vector<std::array<bool, 2>> axis_lower(3, {false, false});
      for (int ax = 0; ax < 3; ++ax) {
        for (int k = 0; k < 2; ++k) {
          const std::string other = k == 0 ? "gwo" : "pso";
          std::vector<double> a, b;
          for (const auto& [seed, fl] : flown["dgwoa"]) {
            auto it = flown[other].find(seed);
            if (it == flown[other].end()) continue;
            a.push_back(it->second.itae[ax]);
            b.push_back(fl.itae[ax]);
          }
          if (a.size() >= 2) {
            axis_p[ax][k] = stats::WilcoxonSignedRank(a, b).p;
            axis_lower[ax][k] = stats::Median(b) < stats::Median(a);
            ps.push_back(axis_p[ax][k]);
          }
        }
      }
      const std::vector<double> holm = stats::Holm(ps);
      size_t hi = 0;
      for (int ax = 0; ax < 3; ++ax) {
        for (int k = 0; k < 2; ++k) {
          if (!std::isnan(axis_p[ax][k])) axis_p[ax][k] = holm[hi++];
        }
      }
      std::string reproduced, not_reproduced;
      for (int ax = 0; ax < 3; ++ax) {
        md << "| " << kAxis[ax] << " | ";
        for (const char* pa : {"dgwoa", "gwo", "pso"}) {
          for (const auto& row : kPaperItae) {
            if (std::string(row.algorithm) == pa) md << Fmt("%.4g", row.itae[ax]) << (std::string(pa) == "pso" ? "" : " / ");
          }
        }
        md << " | " << Fmt("%.4g", kReferenceItae[ax]) << " |";
        for (const auto& a : algs) {
          std::vector<double> v;
          for (const auto& [seed, fl] : flown[a]) v.push_back(fl.itae[ax]);
          md << " " << MedianIqr(v) << " |";
        }
        md << " " << Fmt("%.3g", axis_p[ax][0]) << " | " << Fmt("%.3g", axis_p[ax][1]) << " |\n";
        const bool lowest = axis_lower[ax][0] && axis_lower[ax][1] && axis_p[ax][0] < 0.05 && axis_p[ax][1] < 0.05;
        std::string& list = lowest ? reproduced : not_reproduced;
        list += (list.empty() ? "" : ", ") + std::string(kAxis[ax]);
      }
      md << "\n";
      table4_verdict = !complete              ? "incomplete"
                       : not_reproduced.empty() ? "reproduced on every axis"
                       : reproduced.empty()     ? "not shown on any axis (DGWOA not significantly lowest)"
                                                : "DGWOA significantly lowest on " + reproduced + " only";

      const AttitudeRiseBound att_bound = AttitudeStepRiseBound(quadsim::PlantParams{}, kAttitudeStep);
      md << "**Table 3: the first step of each axis on Case 3** (the square: z steps at 0 s, y at 10 s, x at 30 s) "
         << "and the attitude loop's own step of " << Fmt("%.1f", kAttitudeStep) << " rad in phi, theta and psi from "
         << "hover (the paper: \"the position and attitude control parameters have step inputs\"; "
         << "`quadsim::AttitudeStep` runs the simulation's cascade with the horizontal gains at zero and commands "
         << "the tilt through the feed-forward that the small-angle inversion turns into it). Median over the runs "
         << "of the 10-90 % rise time, the settling time into the 2 % band and the overshoot; the paper's values "
         << "beside.\n\n";
      Table3Rows(flown, algs, true, md);
      // The attitude rows' bound: the fastest rise the rotors allow for a step of any height up to
      // the paper's apparent unit step (its Max column is about 1), against its fastest attitude rise.
      double paper_fastest_att = INFINITY;
      for (const auto& row : kPaperSteps) {
        for (int ax = 3; ax < 6; ++ax) paper_fastest_att = std::min(paper_fastest_att, row.rise[ax]);
      }
      const AttitudeRiseBound unit = AttitudeStepRiseBound(quadsim::PlantParams{}, 1.0);
      md << "\nThe rotors bound the attitude loop too: one rotor at Omega_max and its opposite stopped give a roll or "
         << "pitch acceleration of at most l b Omega_max^2 / I = " << Fmt("%.0f", att_bound.roll_pitch_accel)
         << " rad/s^2, and two rotors against the other two a yaw acceleration of at most 2 d Omega_max^2 / I_z = "
         << Fmt("%.1f", att_bound.yaw_accel) << " rad/s^2. A " << Fmt("%.1f", kAttitudeStep) << " rad step therefore "
         << "rises in no less than " << Fmt("%.1f ms", 1e3 * att_bound.roll_pitch_rise_s) << " (roll, pitch) and "
         << Fmt("%.0f ms", 1e3 * att_bound.yaw_rise_s) << " (yaw), a 1 rad step in no less than "
         << Fmt("%.0f ms", 1e3 * unit.roll_pitch_rise_s) << " and " << Fmt("%.0f ms", 1e3 * unit.yaw_rise_s)
         << "; the paper's attitude rise times go down to " << Fmt("%.2f ms", 1e3 * paper_fastest_att)
         << ", a step of at most " << Fmt("%.2g", std::pow(paper_fastest_att / unit.roll_pitch_rise_s, 2))
         << " rad if it were the fastest roll the rotors allow. (A test flies random gain sets and checks that "
         << "no simulated attitude step rises faster than the bound.)\n";
      table3_attitude = "attitude steps of " + Fmt("%.1f", kAttitudeStep) + " rad rise in " +
                        MedianOfRow(flown, algs, 3) + " (phi), " + MedianOfRow(flown, algs, 4) + " (theta), " +
                        MedianOfRow(flown, algs, 5) + " (psi) for DGWOA / GWO / PSO; the rotors allow no less than " +
                        Fmt("%.1f ms", 1e3 * att_bound.roll_pitch_rise_s) + " (roll, pitch) and " +
                        Fmt("%.0f ms", 1e3 * att_bound.yaw_rise_s) + " (yaw)";
      md << "\nThese gains were tuned for Case 1's ITAE alone (the paper's objective), which does not see the "
         << "overshoot of a step; the project's default objective does ([model.md](" << docs << "model.md)).\n\n";
    }

    // Fig. 8 and Fig. 9 from the same flights: medians per algorithm, and Wilcoxon against DGWOA
    // paired by seed (Holm over the comparisons of each table).
    std::string fig8_verdict, fig9_verdict;
    if (!flown.empty()) {
      struct Column {
        std::string name;
        std::function<double(const Flown&)> get;
        const char* fmt;
      };
      auto table = [&](const std::vector<Column>& cols, std::vector<std::pair<bool, double>>* dg_vs) {
        md << "| algorithm |";
        for (const auto& c : cols) md << " " << c.name << " |";
        md << "\n|---|";
        for (size_t k = 0; k < cols.size(); ++k) md << "---|";
        md << "\n";
        std::vector<double> ps;
        std::vector<bool> lower;
        for (const auto& c : cols) {
          for (const char* other : {"gwo", "pso"}) {
            std::vector<double> a, b;
            for (const auto& [seed, fl] : flown["dgwoa"]) {
              auto it = flown[other].find(seed);
              if (it == flown[other].end() || std::isnan(c.get(fl)) || std::isnan(c.get(it->second))) continue;
              a.push_back(c.get(it->second));
              b.push_back(c.get(fl));
            }
            ps.push_back(a.size() >= 2 ? stats::WilcoxonSignedRank(a, b).p : 1.0);
            lower.push_back(a.size() >= 2 && stats::Median(b) < stats::Median(a));
          }
        }
        const std::vector<double> holm = stats::Holm(ps);
        for (size_t k = 0; k < holm.size(); ++k) dg_vs->push_back({lower[k], holm[k]});
        for (const auto& a : algs) {
          md << "| " << Upper(a) << " |";
          for (size_t c = 0; c < cols.size(); ++c) {
            std::vector<double> v;
            for (const auto& [seed, fl] : flown[a]) {
              if (!std::isnan(cols[c].get(fl))) v.push_back(cols[c].get(fl));
            }
            md << " " << MedianIqr(v, cols[c].fmt);
            if (a != "dgwoa") {
              const size_t k = 2 * c + (a == "gwo" ? 0 : 1);
              if (k < holm.size()) md << " (p " << Fmt("%.2g", holm[k]) << ")";
            }
            md << " |";
          }
          md << "\n";
        }
        md << "\n";
      };
      auto verdict = [&](const std::vector<std::pair<bool, double>>& v) {
        bool all = true, none = true;
        for (const auto& [lower, p] : v) {
          const bool ok = lower && p < 0.05;
          all = all && ok;
          none = none && !ok;
        }
        return !complete ? std::string("incomplete")
               : all     ? std::string("reproduced (DGWOA significantly lowest in every column)")
               : none    ? std::string("not shown (DGWOA not significantly lowest in any column)")
                         : std::string("in part (DGWOA significantly lowest in some columns only)");
      };
      md << "**Fig. 8: control effort** on Case 1: the energy E of eq. 30 and the fraction of steps with a "
         << "clamped rotor; median [IQR], p of Wilcoxon against DGWOA (Holm).\n\n";
      std::vector<std::pair<bool, double>> v8;
      table({{"energy E", [](const Flown& f) { return f.energy; }, "%.4g"},
             {"rotor saturation", [](const Flown& f) { return f.saturation; }, "%.3g"}},
            &v8);
      fig8_verdict = verdict(v8);
      md << "**Fig. 9: the paper's wind pulses** (1 N along x at 30 s for 1 s, along y at 80 s) on Case 1: the "
         << "largest deviation from the same flight without wind, and the time from the pulse until the "
         << "deviation stays within " << Fmt("%.0f cm", kWindBand * 100) << " (a recovery as long as the rest of "
         << "the window, 50 s for x and 20 s for y, means it was still outside the band when the next pulse came or "
         << "the flight ended). Then the measurement noise of spec §3 (0.01 m, 0.01 m/s, 0.001 rad, 0.001 rad/s, one "
         << "fixed sequence for every run) on Case 1 without wind: the RMS distance of the position from the flight "
         << "without noise, and the energy E the controller spends on it (Fig. 8's fluctuating control signal).\n\n";
      std::vector<std::pair<bool, double>> v9;
      table({{"x peak [m]", [](const Flown& f) { return f.wind_peak[0]; }, "%.3g"},
             {"x recovery [s]", [](const Flown& f) { return f.wind_recovery[0]; }, "%.3g"},
             {"y peak [m]", [](const Flown& f) { return f.wind_peak[1]; }, "%.3g"},
             {"y recovery [s]", [](const Flown& f) { return f.wind_recovery[1]; }, "%.3g"},
             {"noise: position RMS [cm]", [](const Flown& f) { return 100 * f.noise_rms; }, "%.3g"},
             {"noise: energy E", [](const Flown& f) { return f.noise_energy; }, "%.4g"}},
            &v9);
      fig9_verdict = verdict(v9);
    }

    // The claims this experiment speaks to.
    // What a log-axis convergence figure shows is the knee (within a factor 2 of the final value);
    // the order of the algorithms there is the figure's claim.
    const bool order = knee_median.count("dgwoa") && knee_median.count("gwo") && knee_median.count("pso") &&
                       knee_median["dgwoa"] < knee_median["gwo"] && knee_median["gwo"] < knee_median["pso"];
    auto shown = [](std::map<std::string, double>& m, const char* a) {
      return m.count(a) ? Fmt("%.0f", m[a]) : std::string("-");
    };
    summary << "| Fig. 4: DGWOA converges first (iteration 7; GWO 15, PSO 30) | 7 / 15 / 30 | median generation at "
            << "which the curve comes within a factor 2 of its final value (the knee of a log plot): "
            << shown(knee_median, "dgwoa") << " / " << shown(knee_median, "gwo") << " / " << shown(knee_median, "pso")
            << "; within 1 % of it: " << shown(flat_median, "dgwoa") << " / " << shown(flat_median, "gwo") << " / "
            << shown(flat_median, "pso") << " | "
            << (!complete ? "incomplete" : order ? "the order holds at the knee"
                                                  : "not reproduced: the order at the knee differs")
            << " |\n";
    summary << "| Table 4 and the text: DGWOA reaches the lowest objective (ITAE) | DGWOA lowest | median f ";
    for (const bench::Summary& s : cmp) summary << Upper(s.algorithm) << " " << Fmt("%.4g", s.median) << ", ";
    summary << "over " << fewest << " seeds per algorithm | "
            << (!complete ? "incomplete"
                : dg_best ? "reproduced (lower than both, Wilcoxon-Holm p < 0.05)"
                : other_better ? "not reproduced: another algorithm ends significantly lower"
                               : "in part: DGWOA is not significantly lower than every other");
    // Each comparison as it came out, so that "in part" says against which.
    if (complete && dg) {
      for (const bench::Summary& s : cmp) {
        if (s.reference) continue;
        const bool sig = s.p_wilcoxon_holm < 0.05;
        summary << "; against " << Upper(s.algorithm) << ": "
                << (sig ? (dg->median < s.median ? "DGWOA lower" : "DGWOA higher") : "no significant difference")
                << " (p " << Fmt("%.2g", s.p_wilcoxon_holm) << ", A12 " << Fmt("%.2f", s.a12) << ")";
      }
    }
    summary << " |\n";
    if (!fig8_verdict.empty()) {
      summary << "| Fig. 8: DGWOA's control signal fluctuates less than PSO's; PSO spends much control energy | "
              << "DGWOA least effort | energy E and rotor saturation of every run's gains on Case 1 (section below) | "
              << fig8_verdict << " |\n";
      summary << "| Fig. 9: DGWOA attenuates wind pulses quickly with tiny peaks | DGWOA smallest, quickest | "
              << "peak deviation and recovery after the paper's pulses (section below) | " << fig9_verdict << " |\n";
    }
    if (!table3_attitude.empty()) {
      double fastest = INFINITY, slowest = 0;
      for (const auto& row : kPaperSteps) {
        for (int ax = 3; ax < 6; ++ax) {
          fastest = std::min(fastest, row.rise[ax]);
          slowest = std::max(slowest, row.rise[ax]);
        }
      }
      // The paper's steps look like unit steps (its Max column is about 1): below the bound for
      // 1 rad, its rise times cannot be this plant's.
      const bool below = fastest < AttitudeStepRiseBound(quadsim::PlantParams{}, 1.0).roll_pitch_rise_s;
      summary << "| Table 3's attitude rows: phi, theta and psi rise in " << Fmt("%.3g ms", 1e3 * fastest) << " to "
              << Fmt("%.3g s", slowest) << " | as printed | " << table3_attitude << " | "
              << (!complete ? "incomplete"
                  : below   ? "not reproducible on this plant: the paper's fastest are below what the rotors allow"
                            : "see the section")
              << " |\n";
    }
    if (!table4_verdict.empty()) {
      summary << "| Table 4: DGWOA has the lowest ITAE on x, y and z | x 0.0263, y 263, z 8.06 (lowest on y, z) | "
              << "medians of every run's gains flown on Case 1, Wilcoxon-Holm against GWO and PSO (section below) | "
              << table4_verdict << " |\n";
    }
  }

  const std::string wall = compute_s >= 3600 ? Fmt("%.1f hours", compute_s / 3600) : Fmt("%.0f minutes", compute_s / 60);
  std::ofstream f(out_path);
  if (!f) throw std::invalid_argument("cannot write '" + out_path + "'");
  f << "# Reproducing the paper\n\n"
    << "What Priya and Kamlu (2023) claim, beside what this project measures on the same model "
    << "([model.md](" << docs << "model.md)) with the same three algorithms ([optimizers.md](" << docs
    << "optimizers.md)). Every number "
    << "below is computed from the per-run data in `" << data_dir_shown << "` (one row and one convergence curve "
    << "per run) and from the model's parameters; `" << data_dir_shown << "/runs.csv` has one row per run with "
    << "every quantity measured here. `bash deploy/reproduce.sh` runs what is missing of the plan and "
    << "writes this page; `bash deploy/reproduce.sh --from-data` only writes it again; `--quick` runs a small "
    << "plan for a first look.\n\n"
    << "Plan \"" << plan << "\": " << seeds_planned << " seeds of each algorithm. " << total_runs << " runs, "
    << wall << " of wall time in all.\n\n"
    << "## Summary\n\n| the paper's claim | the paper | this project | verdict |\n|---|---|---|---|\n"
    << summary.str() << "\n"
    << "Where a row's budget is below Table 6's 10,000 evaluations per run, the plan ran it at that reduced "
       "budget to keep the whole plan within a few hours on two cores; its verdict holds for that budget only.\n\n"
    << md.str();
  if (!runs_csv_path.empty()) WriteRunsCsv(experiments, cache, runs_csv_path);
}

}  // namespace reproduction
